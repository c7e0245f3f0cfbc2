package org.glove.client;

import java.io.ByteArrayOutputStream;
import java.nio.charset.StandardCharsets;

/**
 * How fast the Java decoder is against the 350 Hz stream: frames decoded per second of CPU, the
 * real-time factor, and the speed-up over a baseline measured in the same run (a plain per-byte
 * transcription of protocol.md section 2.2 with the bit-by-bit CRC). Run by `make clients-bench`.
 */
public final class DecoderBench {
    private DecoderBench() {
    }

    public static void main(String[] args) {
        int rate = 350;
        int frames = 60 * rate;                       // one minute of stream
        byte[] stream = makeStream(frames);
        System.out.printf("DecoderBench: %d frames, %d bytes (60 s at %d Hz)%n", frames, stream.length, rate);
        double base = best(() -> naive(stream), frames);
        System.out.printf("  %-32s %12.0f frames/s %10.0f x real time%n", "baseline (per byte, bitwise CRC)", base, base / rate);
        for (int chunk : new int[] {27, 4096}) {
            double fps = best(() -> decode(stream, chunk), frames);
            System.out.printf("  %-32s %12.0f frames/s %10.0f x real time %6.1f x baseline%n",
                    "FrameDecoder, " + chunk + "-byte chunks", fps, fps / rate, fps / base);
        }
    }

    /** Best of five runs (after a warm-up), in frames per second. */
    private static double best(java.util.function.LongSupplier run, int frames) {
        if (run.getAsLong() != frames) {
            throw new AssertionError("wrong frame count");
        }
        long bestNs = Long.MAX_VALUE;
        for (int k = 0; k < 5; k++) {
            long t0 = System.nanoTime();
            long n = run.getAsLong();
            bestNs = Math.min(bestNs, System.nanoTime() - t0);
            if (n != frames) {
                throw new AssertionError("wrong frame count");
            }
        }
        return frames / (bestNs * 1e-9);
    }

    private static long decode(byte[] stream, int chunk) {
        long[] count = {0};
        FrameDecoder d = new FrameDecoder(f -> count[0]++);
        for (int i = 0; i < stream.length; i += chunk) {
            d.feed(stream, i, Math.min(chunk, stream.length - i));
        }
        return count[0];
    }

    private static long naive(byte[] b) {
        long frames = 0;
        int i = 0;
        while (i < b.length) {
            if ((b[i] & 0xFF) == 0xA5 && i + 19 <= b.length) {
                int crc = 0xFFFF;
                for (int j = i + 1; j <= i + 16; j++) {
                    crc ^= (b[j] & 0xFF) << 8;
                    for (int k = 0; k < 8; k++) {
                        crc = (crc & 0x8000) != 0 ? ((crc << 1) ^ 0x1021) & 0xFFFF : (crc << 1) & 0xFFFF;
                    }
                }
                boolean range = true;
                for (int k = 0; k < 5; k++) {
                    range &= (b[i + 8 + 2 * k] & 0xFF) <= 3;
                }
                if (range && crc == ((b[i + 17] & 0xFF) | (b[i + 18] & 0xFF) << 8)) {
                    frames++;
                    i += 19;
                    continue;
                }
            }
            i++;
        }
        return frames;
    }

    private static byte[] makeStream(int n) {
        ByteArrayOutputStream out = new ByteArrayOutputStream();
        for (int k = 0; k < n; k++) {
            int[] r = new int[5];
            for (int c = 0; c < 5; c++) {
                r[c] = (k * 37 + c * 11) % 1024;
            }
            out.writeBytes(GloveClientTest.frame(k & 0xFFFF, k * 2857L, r));
            if (k % 100 == 99) {
                out.writeBytes("OK M\n".getBytes(StandardCharsets.US_ASCII));
            }
            if (k % 250 == 249) {
                out.writeBytes(new byte[] {0, (byte) 0xFF, (byte) 0xA5, 10});
            }
        }
        return out.toByteArray();
    }
}
