package org.glove.client;

import static org.junit.jupiter.api.Assertions.assertArrayEquals;
import static org.junit.jupiter.api.Assertions.assertEquals;
import static org.junit.jupiter.api.Assertions.assertFalse;
import static org.junit.jupiter.api.Assertions.assertNotNull;
import static org.junit.jupiter.api.Assertions.assertThrows;
import static org.junit.jupiter.api.Assertions.assertTrue;
import static org.junit.jupiter.api.Assumptions.assumeTrue;

import java.io.BufferedReader;
import java.io.IOException;
import java.io.InputStreamReader;
import java.io.OutputStreamWriter;
import java.io.PrintStream;
import java.io.Writer;
import java.net.Socket;
import java.nio.charset.StandardCharsets;
import java.nio.file.Files;
import java.nio.file.Path;
import java.util.ArrayList;
import java.util.List;
import java.util.concurrent.TimeUnit;
import org.junit.jupiter.api.AfterAll;
import org.junit.jupiter.api.BeforeAll;
import org.junit.jupiter.api.Test;

/**
 * The Java client against the emulator running the real firmware, through its pseudo-terminal,
 * opened by jSerialComm like a real port. clients/tests/with_emulator.py starts the emulator and a
 * control channel (flex millivolts, motor duties on the pins, MCU reset). Skipped, saying why, when
 * the emulator cannot run here or jSerialComm cannot open the pty.
 */
class EmulatorTest {
    private static Process launcher;
    private static String port;
    private static Socket control;
    private static BufferedReader controlIn;
    private static Writer controlOut;
    private static String skip;

    @BeforeAll
    static void startEmulator() throws Exception {
        Path root = Vectors.root();
        String python = System.getenv("GLOVE_PYTHON");
        if (python == null || python.isEmpty()) {
            python = root.resolve(".venv/bin/python").toString();
        }
        if (!Files.isExecutable(Path.of(python))) {
            skip = "no Python at " + python + " to run the emulator (run tools/bootstrap)";
            return;
        }
        launcher = new ProcessBuilder(python, root.resolve("clients/tests/with_emulator.py").toString())
                .redirectError(ProcessBuilder.Redirect.INHERIT).start();
        BufferedReader out = new BufferedReader(new InputStreamReader(launcher.getInputStream(), StandardCharsets.UTF_8));
        String first = out.readLine();          // blocks until the launcher is ready (or died)
        if (first == null || first.startsWith("SKIP")) {
            skip = first == null ? "the emulator launcher exited" : first.substring(5);
            return;
        }
        String[] w = first.split(" ");          // PORT <pty> CONTROL <host:port>
        port = w[1];
        String[] hp = w[3].split(":");
        control = new Socket(hp[0], Integer.parseInt(hp[1]));
        control.setSoTimeout(5000);
        controlIn = new BufferedReader(new InputStreamReader(control.getInputStream(), StandardCharsets.US_ASCII));
        controlOut = new OutputStreamWriter(control.getOutputStream(), StandardCharsets.US_ASCII);
        try (GloveClient probe = GloveClient.open(port)) {
            probe.info();
        } catch (IOException e) {
            skip = "jSerialComm cannot open the emulator's pty " + port + ": " + e.getMessage();
        }
    }

    @AfterAll
    static void stopEmulator() throws Exception {
        if (control != null) {
            control.close();
        }
        if (launcher != null) {
            launcher.getOutputStream().close();   // the launcher serves until its stdin closes
            if (!launcher.waitFor(10, TimeUnit.SECONDS)) {
                launcher.destroy();
            }
        }
    }

    private static synchronized String ctl(String request) throws IOException {
        controlOut.write(request + "\n");
        controlOut.flush();
        String reply = controlIn.readLine();
        if (reply == null || reply.startsWith("error")) {
            throw new IOException("emulator control: " + reply);
        }
        return reply;
    }

    private static int[] pins() throws IOException {
        String[] w = ctl("pwm").split(" ");
        int[] d = new int[5];
        for (int i = 0; i < 5; i++) {
            d[i] = Integer.parseInt(w[i + 1]);
        }
        return d;
    }

    private static GloveClient open() throws IOException {
        assumeTrue(skip == null, skip);
        return GloveClient.open(port);
    }

    private static GloveClient open(GloveClient.Options o) throws IOException {
        assumeTrue(skip == null, skip);
        return GloveClient.open(port, o);
    }

    /** Samples until their device time spans `seconds` after the first one. */
    private static List<Sample> span(GloveClient g, double seconds) throws InterruptedException {
        List<Sample> out = new ArrayList<>();
        Sample first = g.nextSample(2, TimeUnit.SECONDS);
        assertNotNull(first, "no sample");
        out.add(first);
        while (true) {
            Sample s = g.nextSample(2, TimeUnit.SECONDS);
            assertNotNull(s, "the stream stopped");
            if (s.timeSeconds >= first.timeSeconds + seconds) {
                return out;
            }
            out.add(s);
        }
    }

    @Test
    void bannerAndInfo() throws Exception {
        try (GloveClient g = open()) {
            assertEquals("EXTERNAL", g.boot().get("reset"));
            assertEquals(350, g.info().integer("rate"));
            assertEquals(19, g.info().integer("frame_len"));
            assertEquals(0, g.status().integer("tx_dropped"));
        }
    }

    @Test
    void oneSecondOfDeviceTime() throws Exception {
        try (GloveClient g = open()) {
            List<Sample> s = span(g, 1.0);
            assertTrue(s.size() == 350 || s.size() == 351, s.size() + " samples in 1 s (350.02 Hz)");
            for (int i = 1; i < s.size(); i++) {
                assertEquals((s.get(i - 1).seq + 1) & 0xFFFF, s.get(i).seq, "seq");
                long dt = s.get(i).tUs - s.get(i - 1).tUs;
                assertTrue(dt == 2857 || dt == 2858, "spacing " + dt + " us");
            }
            assertEquals(0, g.lost());
        }
    }

    @Test
    void listenerSeesSamplesInOrder() throws Exception {
        try (GloveClient g = open()) {
            java.util.concurrent.BlockingQueue<Integer> seqs = new java.util.concurrent.LinkedBlockingQueue<>();
            g.addSampleListener(s -> seqs.add(s.seq));
            Integer prev = seqs.poll(2, TimeUnit.SECONDS);
            for (int i = 0; i < 100; i++) {
                Integer next = seqs.poll(2, TimeUnit.SECONDS);
                assertNotNull(next);
                assertEquals((prev + 1) & 0xFFFF, next.intValue());
                prev = next;
            }
        }
    }

    @Test
    void flexVoltagesArriveAsAdcReadings() throws Exception {
        try (GloveClient g = open()) {
            int[] mv = {4500, 3500, 2500, 1500, 500};
            for (int ch = 0; ch < 5; ch++) {
                ctl("flex " + ch + " " + mv[ch]);
            }
            long deadline = System.nanoTime() + TimeUnit.SECONDS.toNanos(3);
            int[] got = null;
            boolean ok = false;
            while (!ok && System.nanoTime() < deadline) {   // the link still holds older samples
                Sample s = g.nextSample(1, TimeUnit.SECONDS);
                assertNotNull(s);
                got = s.readings();
                ok = true;
                for (int ch = 0; ch < 5; ch++) {
                    ok &= Math.abs(got[ch] - mv[ch] * 1024.0 / 5000) <= 3;   // ADC = Vin * 1024 / Vref
                }
            }
            assertTrue(ok, "readings " + java.util.Arrays.toString(got));
        }
    }

    @Test
    void motorPwmReachesThePins() throws Exception {
        try (GloveClient g = open()) {
            g.setSafetyTimeout(5000);
            g.setMotors(10, 50, 100, 200, 255);
            assertArrayEquals(new int[] {10, 50, 100, 200, 255}, pins());
            g.setMotor(2, 77);
            assertArrayEquals(new int[] {10, 50, 77, 200, 255}, pins());
            g.stop();
            assertArrayEquals(new int[5], pins());
            assertThrows(IllegalArgumentException.class, () -> g.setMotors(0, 0, 0, 0, 256));
        }
    }

    @Test
    void safetyTimeoutWithoutKeepAliveNoneWithIt() throws Exception {
        GloveClient.Options o = new GloveClient.Options();
        o.keepAlive = false;
        try (GloveClient g = open(o)) {
            int trips = g.status().integer("safety_trips");
            g.setMotors(0, 0, 0, 0, 120);
            span(g, 0.4);
            assertArrayEquals(new int[5], pins(), "motors off after the timeout");
            assertEquals(trips + 1, g.status().integer("safety_trips"));
        }
        try (GloveClient g = open()) {
            g.setSafetyTimeout(600);        // resent every 200 ms: 400 ms slack for a busy machine
            g.setMotors(0, 0, 0, 0, 120);
            span(g, 1.5);
            assertArrayEquals(new int[] {0, 0, 0, 0, 120}, pins(), "the keep-alive keeps it running");
            assertEquals(0, g.status().integer("safety_trips"));
        }
    }

    @Test
    void resetsAreNoticedAndNotLoss() throws Exception {
        try (GloveClient g = open()) {
            g.setStreaming(false);          // no frame cut by this reset: its BOOT line arrives whole
            g.drainSamples(new ArrayList<>());   // the frames before OK E came before its reply
            ctl("reset WATCHDOG");
            Sample s = g.nextSample(3, TimeUnit.SECONDS);
            assertNotNull(s, "streaming again after the boot");
            assertEquals("WATCHDOG", g.boot().get("reset"));
            for (int k = 0; k < 3; k++) {   // while streaming: a cut frame may damage BOOT; INFO tells
                ctl("reset WATCHDOG");
                long deadline = System.nanoTime() + TimeUnit.SECONDS.toNanos(3);
                while (g.resets() < k + 2 && System.nanoTime() < deadline) {
                    g.nextSample(100, TimeUnit.MILLISECONDS);
                }
            }
            assertEquals(4, g.resets());
            span(g, 0.1);
            assertEquals(0, g.lost());
            g.setSafetyTimeout(5000);
            g.setMotors(1, 2, 3, 4, 5);
            assertArrayEquals(new int[] {1, 2, 3, 4, 5}, pins());
        }
    }

    @Test
    void monitorProgramStreamsAndDrivesMotors() throws Exception {
        assumeTrue(skip == null, skip);
        java.io.ByteArrayOutputStream out = new java.io.ByteArrayOutputStream();
        java.io.ByteArrayOutputStream err = new java.io.ByteArrayOutputStream();
        int status = GloveMonitor.run(new String[] {port, "--seconds", "2.2", "--rate", "200"},
                new PrintStream(out, true, "UTF-8"), new PrintStream(err, true, "UTF-8"));
        String text = out.toString("UTF-8");
        assertEquals(0, status, err.toString("UTF-8"));
        assertTrue(text.contains("200 Hz"), text);
        java.util.regex.Matcher m = java.util.regex.Pattern.compile("(\\d+) samples/s  lost 0").matcher(text);
        int reports = 0;
        while (m.find()) {
            reports++;
            int n = Integer.parseInt(m.group(1));
            assertTrue(n >= 199 && n <= 201, "samples per second: " + n + "\n" + text);
        }
        assertEquals(2, reports, text);
    }

    @Test
    void closeLeavesNoThread() throws Exception {
        GloveClient g = open();
        g.setMotors(9, 9, 9, 9, 9);
        g.close();
        assertFalse(GloveClientTest.gloveThreadsAlive());
        assertArrayEquals(new int[5], pins(), "close switched the motors off");
    }
}
