package org.glove.client;

import java.nio.charset.StandardCharsets;
import java.util.Arrays;

/**
 * Incremental decoder of the device's byte stream: sample frames and text lines on one stream
 * (docs/protocol.md section 2.2). Feed it bytes in chunks of any size, exactly as they came from the
 * port; a frame or line split across two calls is completed by the next one. Not thread safe: one
 * reader feeds it.
 *
 * <p>A 0xA5 starts a frame only when its CRC and reading range check out; otherwise only that one
 * byte is dropped, so a true frame within the 18 bytes after it is still found. Other bytes are
 * text; a line holding a byte outside 0x20..0x7E, or cut by a frame, is noise and is discarded.
 */
public final class FrameDecoder {
    public static final int SYNC = 0xA5;
    public static final int FRAME_LEN = 19;
    public static final int ADC_MAX = 1023;
    /** Longer "lines" are noise: keeps memory bounded on garbage without a newline. */
    static final int MAX_LINE = 1024;

    /** Receives what the decoder finds, in stream order, on the thread that calls feed(). */
    public interface Listener {
        void onFrame(Frame frame);

        default void onLine(String line) {
        }
    }

    private final Listener listener;
    private byte[] pending = new byte[0];
    private final byte[] line = new byte[MAX_LINE];
    private int lineLen;
    private boolean lineBad;
    private long lost;
    private long frames;
    private long rejected;
    private int lastSeq = -1;

    public FrameDecoder(Listener listener) {
        this.listener = listener;
    }

    /**
     * Frames missing from the sequence numbers so far: the sum of (seq - prev - 1) mod 65536. A BOOT
     * line (the device restarted, seq begins again) restarts the count.
     */
    public long lost() {
        return lost;
    }

    /** Valid frames decoded so far. */
    public long frames() {
        return frames;
    }

    /** 0xA5 bytes that did not start a valid frame. */
    public long rejected() {
        return rejected;
    }

    /** The device rebooted (a new BOOT line): its seq starts again, which is no loss. */
    public void restartSequence() {
        lastSeq = -1;
    }

    /** Forget all buffered bytes and counters (after the device reset, for example). */
    public void reset() {
        pending = new byte[0];
        lineLen = 0;
        lineBad = false;
        lost = 0;
        frames = 0;
        rejected = 0;
        lastSeq = -1;
    }

    public void feed(byte[] data) {
        feed(data, 0, data.length);
    }

    public void feed(byte[] data, int off, int len) {
        byte[] buf;
        if (pending.length == 0) {
            buf = data;
        } else {
            buf = Arrays.copyOf(pending, pending.length + len);
            System.arraycopy(data, off, buf, pending.length, len);
            off = 0;
            len = buf.length;
        }
        int end = off + len;
        int i = off;
        while (i < end) {
            int b = buf[i] & 0xFF;
            if (b == SYNC) {
                if (end - i < FRAME_LEN) {
                    break;
                }
                if (isFrame(buf, i)) {
                    emitFrame(buf, i);
                    i += FRAME_LEN;
                } else {
                    rejected++;
                    if (lineLen > 0) {
                        lineBad = true;
                    }
                    i++;
                }
            } else if (b == '\n') {
                finishLine();
                i++;
            } else {
                addToLine(b);
                i++;
            }
        }
        pending = Arrays.copyOfRange(buf, i, end);
    }

    private static boolean isFrame(byte[] buf, int at) {
        for (int k = 0; k < 5; k++) {
            if ((buf[at + 8 + 2 * k] & 0xFF) > (ADC_MAX >> 8)) {
                return false;
            }
        }
        int crc = (buf[at + 17] & 0xFF) | (buf[at + 18] & 0xFF) << 8;
        return Crc16.compute(buf, at + 1, 16) == crc;
    }

    private void emitFrame(byte[] buf, int at) {
        int seq = u16(buf, at + 1);
        long tUs = (u16(buf, at + 3) | (long) u16(buf, at + 5) << 16);
        int[] r = new int[5];
        for (int k = 0; k < 5; k++) {
            r[k] = u16(buf, at + 7 + 2 * k);
        }
        if (lastSeq >= 0) {
            lost += (seq - lastSeq - 1) & 0xFFFF;
        }
        lastSeq = seq;
        frames++;
        lineLen = 0;          // a line cut by a frame was damaged: discard it
        lineBad = false;
        listener.onFrame(new Frame(seq, tUs, r));
    }

    private static int u16(byte[] buf, int at) {
        return (buf[at] & 0xFF) | (buf[at + 1] & 0xFF) << 8;
    }

    private void addToLine(int b) {
        if ((b < 0x20 && b != '\r') || b > 0x7E) {
            lineBad = true;
        }
        if (lineLen == MAX_LINE) {
            lineBad = true;   // keep the (discarded) line's length bounded
            return;
        }
        line[lineLen++] = (byte) b;
    }

    private void finishLine() {
        int n = lineLen;
        boolean bad = lineBad;
        lineLen = 0;
        lineBad = false;
        if (n > 0 && line[n - 1] == '\r') {
            n--;
        }
        for (int k = 0; k < n && !bad; k++) {
            bad = line[k] == '\r';
        }
        if (!bad && n > 0) {
            String text = new String(line, 0, n, StandardCharsets.US_ASCII);
            if (text.startsWith("BOOT ")) {
                lastSeq = -1;  // the device restarted: seq begins again, no loss (protocol.md 2.2, step 4)
            }
            listener.onLine(text);
        }
    }
}
