package org.glove.client;

import com.fazecast.jSerialComm.SerialPort;
import java.io.IOException;

/** A serial port through jSerialComm: 115200 baud 8N1, no flow control (docs/protocol.md section 1). */
public final class SerialTransport implements Transport {
    private final SerialPort port;
    private final String name;
    private int timeoutMs = 100;

    /**
     * Open a port by its system name: {@code /dev/ttyACM0}, {@code COM3}, or any device path,
     * pseudo-terminals included (jSerialComm need not have enumerated it).
     */
    public SerialTransport(String name, int baud) throws IOException {
        this.name = name;
        try {
            port = SerialPort.getCommPort(name);
        } catch (RuntimeException e) {
            throw new IOException("no serial port " + name + ": " + e.getMessage(), e);
        }
        port.setComPortParameters(baud, 8, SerialPort.ONE_STOP_BIT, SerialPort.NO_PARITY);
        port.setFlowControl(SerialPort.FLOW_CONTROL_DISABLED);
        port.setComPortTimeouts(SerialPort.TIMEOUT_READ_SEMI_BLOCKING, timeoutMs, 0);
        if (!port.openPort()) {
            throw new IOException("cannot open serial port " + name + " (error " + port.getLastErrorCode()
                    + "): does it exist, and is it free and readable by this user?");
        }
        // Bytes from before the reset (a previous session's unread stream) would run into the BOOT
        // line and make it noise; the board is still in reset now (the bootloader waits ~1.5 s).
        port.flushIOBuffers();
    }

    @Override
    public int read(byte[] buf, int timeoutMs) throws IOException {
        if (timeoutMs != this.timeoutMs) {   // a termios call: only when it changes
            this.timeoutMs = Math.max(1, timeoutMs);
            port.setComPortTimeouts(SerialPort.TIMEOUT_READ_SEMI_BLOCKING, this.timeoutMs, 0);
        }
        int n = port.readBytes(buf, buf.length);
        if (n < 0) {
            throw new IOException("serial port " + name + " failed (unplugged?), error " + port.getLastErrorCode());
        }
        return n;
    }

    @Override
    public void write(byte[] data) throws IOException {
        int done = 0;
        while (done < data.length) {
            int n = port.writeBytes(data, data.length - done, done);
            if (n <= 0) {
                throw new IOException("cannot write to serial port " + name + " (unplugged?)");
            }
            done += n;
        }
    }

    @Override
    public String name() {
        return name;
    }

    @Override
    public void close() {
        port.closePort();
    }
}
