package org.glove.client;

import static org.junit.jupiter.api.Assertions.assertArrayEquals;
import static org.junit.jupiter.api.Assertions.assertEquals;
import static org.junit.jupiter.api.Assertions.assertFalse;
import static org.junit.jupiter.api.Assertions.assertNotNull;
import static org.junit.jupiter.api.Assertions.assertThrows;
import static org.junit.jupiter.api.Assertions.assertTrue;

import java.io.ByteArrayOutputStream;
import java.io.IOException;
import java.nio.charset.StandardCharsets;
import java.util.ArrayList;
import java.util.List;
import java.util.concurrent.BlockingQueue;
import java.util.concurrent.LinkedBlockingQueue;
import java.util.concurrent.TimeUnit;
import org.junit.jupiter.api.AfterEach;
import org.junit.jupiter.api.Test;

/**
 * The client's own logic (banner, replies in order, keep-alive, resets, close) over an in-memory
 * transport whose "device" side the test scripts byte by byte. The real firmware is exercised by
 * EmulatorTest.
 */
class GloveClientTest {
    static final String BOOT = "BOOT glove fw=1.0.0 proto=1 reset=EXTERNAL\n";
    static final String INFO = "INFO fw=1.0.0 proto=1 channels=5 motors=5 rate=350 max_rate=545 "
            + "period_us=2857.0 timeout_ms=250 deadband=0 streaming=1 baud=115200 frame_len=19\n";

    /** The host side reads what the test pushes; what the host writes arrives in {@link #sent} as lines. */
    static final class ScriptedLink implements Transport {
        final BlockingQueue<byte[]> toHost = new LinkedBlockingQueue<>();
        final BlockingQueue<String> sent = new LinkedBlockingQueue<>();
        private final ByteArrayOutputStream partial = new ByteArrayOutputStream();
        volatile boolean closed;
        volatile boolean unplugged;
        /** Replies the "device" gives, by command letter; none: the device stays silent. */
        volatile boolean autoReply = true;

        void push(byte[] b) {
            toHost.add(b);
        }

        void push(String s) {
            push(s.getBytes(StandardCharsets.US_ASCII));
        }

        @Override
        public int read(byte[] buf, int timeoutMs) throws IOException {
            if (unplugged) {
                throw new IOException("device unplugged");
            }
            byte[] b;
            try {
                b = toHost.poll(timeoutMs, TimeUnit.MILLISECONDS);
            } catch (InterruptedException e) {
                return 0;
            }
            if (b == null) {
                return 0;
            }
            System.arraycopy(b, 0, buf, 0, b.length);
            return b.length;
        }

        @Override
        public synchronized void write(byte[] data) throws IOException {
            if (unplugged) {
                throw new IOException("device unplugged");
            }
            for (byte x : data) {
                if (x == '\n') {
                    String line = partial.toString(StandardCharsets.US_ASCII);
                    partial.reset();
                    sent.add(line);
                    if (autoReply) {
                        reply(line);
                    }
                } else {
                    partial.write(x);
                }
            }
        }

        private void reply(String line) {
            char c = line.charAt(0);
            if (c == 'I') {
                push(INFO);
            } else if (c == 'Q') {
                push("STATUS frames=10 overruns=0 tx_dropped=0 rx_rejected=0 safety_trips=0\n");
            } else if (line.equals("R 9999")) {
                push("ERR 3 RANGE\n");
            } else {
                push("OK " + c + "\n");
            }
        }

        @Override
        public String name() {
            return "scripted";
        }

        @Override
        public void close() {
            closed = true;
        }
    }

    static byte[] frame(int seq, long tUs, int... r) {
        byte[] f = new byte[19];
        f[0] = (byte) 0xA5;
        f[1] = (byte) seq;
        f[2] = (byte) (seq >> 8);
        for (int k = 0; k < 4; k++) {
            f[3 + k] = (byte) (tUs >> (8 * k));
        }
        for (int k = 0; k < 5; k++) {
            f[7 + 2 * k] = (byte) r[k];
            f[8 + 2 * k] = (byte) (r[k] >> 8);
        }
        int crc = Crc16.compute(f, 1, 16);
        f[17] = (byte) crc;
        f[18] = (byte) (crc >> 8);
        return f;
    }

    private final List<GloveClient> opened = new ArrayList<>();

    private GloveClient openWithBanner(ScriptedLink link) throws IOException {
        link.push(BOOT + INFO);
        GloveClient.Options o = new GloveClient.Options();
        o.replyTimeoutMs = 500;
        GloveClient g = new GloveClient(link, o);
        opened.add(g);
        return g;
    }

    @AfterEach
    void closeAll() {
        opened.forEach(GloveClient::close);
    }

    static boolean gloveThreadsAlive() {
        return Thread.getAllStackTraces().keySet().stream()
                .anyMatch(t -> t.isAlive() && t.getName().startsWith("glove-"));
    }

    @Test
    void readsBannerAndInfo() throws IOException {
        GloveClient g = openWithBanner(new ScriptedLink());
        assertEquals("EXTERNAL", g.boot().get("reset"));
        assertEquals(350, g.info().integer("rate"));
        assertEquals(545, g.info().integer("max_rate"));
    }

    @Test
    void samplesReachListenerAndQueueInOrderWithLostCounts() throws Exception {
        ScriptedLink link = new ScriptedLink();
        GloveClient g = openWithBanner(link);
        BlockingQueue<Sample> heard = new LinkedBlockingQueue<>();
        g.addSampleListener(heard::add);
        byte[] a = frame(1, 2857, 1, 2, 3, 4, 1023);
        byte[] b = frame(4, 4 * 2857, 5, 6, 7, 8, 9);     // seq 2 and 3 lost
        byte[] both = new byte[38];
        System.arraycopy(a, 0, both, 0, 19);
        System.arraycopy(b, 0, both, 19, 19);
        link.push(java.util.Arrays.copyOfRange(both, 0, 7));   // split mid-frame
        link.push(java.util.Arrays.copyOfRange(both, 7, 38));
        Sample s1 = heard.poll(2, TimeUnit.SECONDS);
        Sample s2 = heard.poll(2, TimeUnit.SECONDS);
        assertNotNull(s2);
        assertArrayEquals(new int[] {1, 2, 3, 4, 1023}, s1.readings());
        assertEquals(4 * 2857e-6, s2.timeSeconds, 1e-12);
        assertEquals(2, s2.lostBefore);
        assertEquals(2, g.lost());
        assertEquals(1, g.nextSample(1, TimeUnit.SECONDS).seq);
        assertEquals(4, g.nextSample(1, TimeUnit.SECONDS).seq);
    }

    @Test
    void deviceTimeUnwrapsAcrossTheWrapOfTus() throws Exception {
        ScriptedLink link = new ScriptedLink();
        GloveClient g = openWithBanner(link);
        link.push(frame(0, 4_294_966_000L, 0, 0, 0, 0, 0));
        link.push(frame(1, 1_000L, 0, 0, 0, 0, 0));
        g.nextSample(2, TimeUnit.SECONDS);
        Sample s = g.nextSample(2, TimeUnit.SECONDS);
        assertEquals((4_294_967_296L + 1_000L) * 1e-6, s.timeSeconds, 1e-9);
    }

    @Test
    void commandsSendSpecLinesAndGetTheirReplies() throws Exception {
        ScriptedLink link = new ScriptedLink();
        GloveClient g = openWithBanner(link);
        g.setMotors(0, 120, 255, 0, 0);
        g.setMotor(4, 7);
        g.stop();
        assertEquals(10, g.status().integer("frames"));
        assertEquals(List.of("M 0 120 255 0 0", "S 4 7", "X", "Q"), drain(link.sent));
        ProtocolException err = assertThrows(ProtocolException.class, () -> g.command("R 9999\n"));
        assertTrue(err.getMessage().contains("ERR 3 RANGE"), err.getMessage());
        assertThrows(IllegalArgumentException.class, () -> g.setMotors(0, 0, 0, 0, 256));
        assertThrows(IllegalArgumentException.class, () -> g.setRate(546));
        drain(link.sent);
        g.setRate(100);
        assertEquals(List.of("R 100", "I"), drain(link.sent), "a range error sends nothing");
    }

    @Test
    void silentDeviceTimesOutWithAClearError() throws Exception {
        ScriptedLink link = new ScriptedLink();
        GloveClient g = openWithBanner(link);
        link.autoReply = false;
        IOException e = assertThrows(IOException.class, g::status);
        assertTrue(e.getMessage().contains("no reply to Q"), e.getMessage());
        link.autoReply = true;
        assertEquals(10, g.status().integer("frames"), "later commands work again");
    }

    @Test
    void noBannerFallsBackToAskingForInfo() throws Exception {
        ScriptedLink link = new ScriptedLink();
        GloveClient.Options o = new GloveClient.Options();
        o.bootTimeoutMs = 200;
        GloveClient g = new GloveClient(link, o);
        opened.add(g);
        assertTrue(g.boot().isEmpty());
        assertEquals(350, g.info().integer("rate"));
    }

    @Test
    void wrongProtocolVersionIsRefused() {
        ScriptedLink link = new ScriptedLink();
        link.push("BOOT glove fw=9.0.0 proto=2 reset=EXTERNAL\n" + INFO.replace("proto=1", "proto=2"));
        ProtocolException e = assertThrows(ProtocolException.class, () -> new GloveClient(link, new GloveClient.Options()));
        assertTrue(e.getMessage().contains("protocol 2"), e.getMessage());
        assertTrue(link.closed);
        assertFalse(gloveThreadsAlive(), "no thread left after a failed open");
    }

    @Test
    void keepAliveResendsRunningMotorsAndStopsAfterStop() throws Exception {
        ScriptedLink link = new ScriptedLink();
        link.push(BOOT + INFO.replace("timeout_ms=250", "timeout_ms=30"));
        GloveClient g = new GloveClient(link, new GloveClient.Options());
        opened.add(g);
        g.setMotors(1, 0, 0, 0, 0);
        assertEquals("M 1 0 0 0 0", link.sent.poll(1, TimeUnit.SECONDS));
        assertEquals("M 1 0 0 0 0", link.sent.poll(1, TimeUnit.SECONDS), "keep-alive");
        assertEquals("M 1 0 0 0 0", link.sent.poll(1, TimeUnit.SECONDS), "keep-alive");
        g.stop();
        assertEquals(10, g.status().integer("frames"), "keep-alive replies did not shift command replies");
        List<String> after = drain(link.sent);
        assertEquals("Q", after.get(after.size() - 1));
        assertEquals(after.indexOf("X") + 1, after.size() - 1, "nothing resent after stop: " + after);
    }

    @Test
    void resetMidStreamIsCountedAndNotLoss() throws Exception {
        ScriptedLink link = new ScriptedLink();
        GloveClient g = openWithBanner(link);
        BlockingQueue<String> lines = new LinkedBlockingQueue<>();
        g.addLineListener(lines::add);
        link.push(frame(500, 500 * 2857L, 1, 1, 1, 1, 1));
        link.push("BOOT glove fw=1.0.0 proto=1 reset=WATCHDOG\n" + INFO);
        link.push(frame(0, 0, 2, 2, 2, 2, 2));
        assertEquals(500, g.nextSample(2, TimeUnit.SECONDS).seq);
        assertEquals(0, g.nextSample(2, TimeUnit.SECONDS).seq);
        assertTrue(lines.poll(2, TimeUnit.SECONDS).contains("reset=WATCHDOG"));
        assertEquals(1, g.resets());
        assertEquals("WATCHDOG", g.boot().get("reset"));
        assertEquals(0, g.lost());
    }

    @Test
    void bannerInfoAfterADamagedBootIsARestartEvenWithAReplyInFlight() throws Exception {
        ScriptedLink link = new ScriptedLink();
        GloveClient g = openWithBanner(link);
        link.autoReply = false;
        java.util.concurrent.CompletableFuture<Protocol.Message> status =
                java.util.concurrent.CompletableFuture.supplyAsync(() -> {
                    try {
                        return g.status();
                    } catch (IOException e) {
                        throw new java.util.concurrent.CompletionException(e);
                    }
                });
        assertEquals("Q", link.sent.poll(2, TimeUnit.SECONDS), "Q sent, its reply in flight");
        link.push(frame(700, 700 * 2857L, 1, 1, 1, 1, 1));
        // A reset cut a frame, whose bytes ran into BOOT (noise now); INFO follows intact.
        link.push(new byte[] {(byte) 0xA5, 7, 0, 1, 2, 3});
        link.push("BOOT glove fw=1.0.0 proto=1 reset=WATCHDOG\n" + INFO);
        link.push(frame(0, 0, 2, 2, 2, 2, 2));
        assertEquals(700, g.nextSample(2, TimeUnit.SECONDS).seq);
        assertEquals(0, g.nextSample(2, TimeUnit.SECONDS).seq);
        assertEquals(1, g.resets(), "the INFO was taken as the banner, not as the reply to Q");
        assertTrue(g.boot().isEmpty(), "the damaged BOOT line is not read: " + g.boot());
        assertEquals(0, g.lost());
        java.util.concurrent.ExecutionException e = assertThrows(java.util.concurrent.ExecutionException.class,
                () -> status.get(2, TimeUnit.SECONDS));
        assertTrue(e.getCause().getMessage().contains("no reply to Q"), e.getCause().getMessage());
    }

    @Test
    void unpluggedPortFailsCommandsClearly() throws Exception {
        ScriptedLink link = new ScriptedLink();
        GloveClient g = openWithBanner(link);
        link.unplugged = true;
        IOException e = assertThrows(IOException.class, () -> {
            for (int k = 0; k < 50; k++) {
                g.status();          // fails at once when the write fails, or when the reader saw it
            }
        });
        assertTrue(e.getMessage().contains("unplugged") || e.getMessage().contains("failed"), e.getMessage());
        g.close();
        assertFalse(gloveThreadsAlive());
    }

    @Test
    void closeLeavesNoThreadAndStopsMotors() throws Exception {
        ScriptedLink link = new ScriptedLink();
        GloveClient g = openWithBanner(link);
        g.setMotors(9, 9, 9, 9, 9);
        assertTrue(gloveThreadsAlive());
        g.close();
        g.close();
        assertFalse(gloveThreadsAlive(), "threads left after close");
        assertTrue(link.closed);
        List<String> sent = drain(link.sent);
        assertEquals("X", sent.get(sent.size() - 1), "motors off on close: " + sent);
        assertThrows(IOException.class, g::status);
    }

    private static List<String> drain(BlockingQueue<String> q) {
        List<String> out = new ArrayList<>();
        q.drainTo(out);
        return out;
    }
}
