package org.glove.client;

/**
 * CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no reflection, no final XOR), the
 * checksum of every sample frame (docs/protocol.md section 2.1). Table driven: one lookup per byte.
 */
public final class Crc16 {
    private static final int[] TABLE = new int[256];

    static {
        for (int b = 0; b < 256; b++) {
            int c = b << 8;
            for (int k = 0; k < 8; k++) {
                c = (c & 0x8000) != 0 ? ((c << 1) ^ 0x1021) : (c << 1);
                c &= 0xFFFF;
            }
            TABLE[b] = c;
        }
    }

    private Crc16() {
    }

    /** The CRC of {@code len} bytes of {@code data} starting at {@code off}, as 0..65535. */
    public static int compute(byte[] data, int off, int len) {
        int crc = 0xFFFF;
        for (int i = off; i < off + len; i++) {
            crc = ((crc << 8) & 0xFFFF) ^ TABLE[((crc >>> 8) ^ data[i]) & 0xFF];
        }
        return crc;
    }

    public static int compute(byte[] data) {
        return compute(data, 0, data.length);
    }
}
