package org.glove.client;

import static org.junit.jupiter.api.Assertions.assertEquals;
import static org.junit.jupiter.api.Assertions.assertTrue;

import com.google.gson.JsonArray;
import com.google.gson.JsonElement;
import com.google.gson.JsonObject;
import java.util.ArrayList;
import java.util.List;
import java.util.stream.Stream;
import org.junit.jupiter.api.DynamicTest;
import org.junit.jupiter.api.Test;
import org.junit.jupiter.api.TestFactory;

/** The decoder and CRC against docs/protocol/vectors.json. */
class FrameDecoderVectorsTest {

    private static final class Collected implements FrameDecoder.Listener {
        final List<Frame> frames = new ArrayList<>();
        final List<String> lines = new ArrayList<>();

        @Override
        public void onFrame(Frame frame) {
            frames.add(frame);
        }

        @Override
        public void onLine(String line) {
            lines.add(line);
        }
    }

    private static Frame frameOf(JsonObject f) {
        JsonArray r = f.getAsJsonArray("readings");
        int[] readings = new int[r.size()];
        for (int i = 0; i < readings.length; i++) {
            readings[i] = r.get(i).getAsInt();
        }
        return new Frame(f.get("seq").getAsInt(), f.get("t_us").getAsLong(), readings);
    }

    @Test
    void crcVectors() {
        for (JsonElement e : Vectors.load().getAsJsonArray("crc")) {
            JsonObject c = e.getAsJsonObject();
            assertEquals(c.get("crc").getAsInt(), Crc16.compute(Vectors.hex(c.get("data").getAsString())),
                    "crc of " + c.get("data").getAsString());
        }
    }

    @Test
    void frameVectorsDecodeExactly() {
        for (JsonElement e : Vectors.load().getAsJsonArray("frames")) {
            JsonObject f = e.getAsJsonObject();
            Collected got = new Collected();
            new FrameDecoder(got).feed(Vectors.hex(f.get("bytes").getAsString()));
            assertEquals(List.of(frameOf(f)), got.frames, f.get("name").getAsString());
            assertTrue(got.lines.isEmpty());
        }
    }

    /** Each stream fed whole, byte by byte, and in uneven chunks of 1..7 bytes. */
    @TestFactory
    Stream<DynamicTest> streams() {
        List<DynamicTest> tests = new ArrayList<>();
        for (JsonElement e : Vectors.load().getAsJsonArray("streams")) {
            JsonObject s = e.getAsJsonObject();
            for (int chunk : new int[] {0, 1, 7}) {
                String name = s.get("name").getAsString() + (chunk == 0 ? " (whole)" : " (chunks of " + chunk + ")");
                tests.add(DynamicTest.dynamicTest(name, () -> checkStream(s, chunk)));
            }
        }
        return tests.stream();
    }

    private static void checkStream(JsonObject s, int chunk) {
        byte[] bytes = Vectors.hex(s.get("bytes").getAsString());
        Collected got = new Collected();
        FrameDecoder dec = new FrameDecoder(got);
        int i = 0;
        int step = 0;
        while (i < bytes.length) {
            int n = chunk == 0 ? bytes.length : chunk == 1 ? 1 : (++step * 5) % chunk + 1;
            n = Math.min(n, bytes.length - i);
            byte[] part = new byte[n + 3];          // offset and slack: feed(data, off, len) honours both
            System.arraycopy(bytes, i, part, 2, n);
            dec.feed(part, 2, n);
            i += n;
        }
        List<Frame> want = new ArrayList<>();
        for (JsonElement f : s.getAsJsonArray("frames")) {
            want.add(frameOf(f.getAsJsonObject()));
        }
        List<String> wantLines = new ArrayList<>();
        for (JsonElement l : s.getAsJsonArray("lines")) {
            wantLines.add(l.getAsString());
        }
        assertEquals(want, got.frames, "frames");
        assertEquals(wantLines, got.lines, "lines");
        assertEquals(s.get("lost").getAsLong(), dec.lost(), "lost");
    }

    @Test
    void everySingleBitFlipIsRejected() {
        JsonObject f = Vectors.load().getAsJsonArray("frames").get(2).getAsJsonObject();
        byte[] good = Vectors.hex(f.get("bytes").getAsString());
        for (int bit = 0; bit < 8 * good.length; bit++) {
            byte[] both = new byte[2 * good.length];
            System.arraycopy(good, 0, both, 0, good.length);
            System.arraycopy(good, 0, both, good.length, good.length);
            both[bit / 8] ^= (byte) (1 << (bit % 8));
            Collected got = new Collected();
            new FrameDecoder(got).feed(both);
            assertEquals(List.of(frameOf(f)), got.frames, "bit " + bit);
        }
    }

    @Test
    void garbageWithoutNewlineStaysBounded() {
        Collected got = new Collected();
        FrameDecoder dec = new FrameDecoder(got);
        byte[] junk = new byte[10_000];
        java.util.Arrays.fill(junk, (byte) 'x');
        dec.feed(junk);
        dec.feed("\nOK M\n".getBytes(java.nio.charset.StandardCharsets.US_ASCII));
        assertEquals(List.of("OK M"), got.lines, "the endless line is discarded, the next one kept");
    }
}
