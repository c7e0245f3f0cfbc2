package org.glove.client;

import java.io.IOException;

/**
 * The byte link to the glove. {@link SerialTransport} is the real serial port; tests and other links
 * (a socket bridge, a replay) can supply their own.
 */
public interface Transport extends AutoCloseable {
    /**
     * Read what is available into buf, waiting up to timeoutMs for the first byte.
     *
     * @return the number of bytes read, 0 on timeout
     * @throws IOException when the link is gone (unplugged, closed)
     */
    int read(byte[] buf, int timeoutMs) throws IOException;

    void write(byte[] data) throws IOException;

    /** A human-readable name for messages (the port name). */
    String name();

    @Override
    void close();
}
