package org.glove.client;

/** The device said something this client cannot accept (wrong protocol version, an ERR reply, ...). */
public class ProtocolException extends RuntimeException {
    private static final long serialVersionUID = 1L;

    public ProtocolException(String message) {
        super(message);
    }
}
