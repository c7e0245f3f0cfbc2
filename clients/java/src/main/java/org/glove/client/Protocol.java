package org.glove.client;

import java.util.Collections;
import java.util.LinkedHashMap;
import java.util.Map;

/**
 * The text side of protocol v1: command lines to the device, reply lines from it
 * (docs/protocol.md sections 2.3 and 3). Arguments are checked against the spec's ranges before
 * anything is sent, so a wrong call throws {@link IllegalArgumentException} instead of costing an
 * {@code ERR 3 RANGE} round trip.
 */
public final class Protocol {
    /** The protocol version this client speaks; a device reporting another one is refused. */
    public static final int VERSION = 1;
    public static final int CHANNELS = 5;
    public static final int MOTORS = 5;
    public static final int PWM_MAX = 255;
    public static final int TIMEOUT_MIN_MS = 10;
    public static final int TIMEOUT_MAX_MS = 10000;
    public static final int DEADBAND_MAX = 254;
    /** The highest rate at 115200 baud; INFO's max_rate says it for the device at hand. */
    public static final int DEFAULT_MAX_RATE = 545;
    private static final String[] ERRORS = {"UNKNOWN", "SYNTAX", "RANGE", "TOOLONG", "BADBYTE"};

    private Protocol() {
    }

    /** The name of an error code 1..5 ({@code ERR 3 RANGE}: 3 -> "RANGE"), or null. */
    public static String errorName(int code) {
        return code >= 1 && code <= ERRORS.length ? ERRORS[code - 1] : null;
    }

    /** {@code M v0 v1 v2 v3 v4\n}: all five motors, PWM 0..255 each. */
    public static String motors(int... pwm) {
        if (pwm.length != MOTORS) {
            throw new IllegalArgumentException("M takes " + MOTORS + " PWM values, got " + pwm.length);
        }
        StringBuilder sb = new StringBuilder("M");
        for (int v : pwm) {
            check("PWM value", v, 0, PWM_MAX);
            sb.append(' ').append(v);
        }
        return sb.append('\n').toString();
    }

    /** {@code S i v\n}: one motor. */
    public static String motor(int index, int pwm) {
        check("motor index", index, 0, MOTORS - 1);
        check("PWM value", pwm, 0, PWM_MAX);
        return "S " + index + " " + pwm + "\n";
    }

    public static String stop() {
        return "X\n";
    }

    public static String info() {
        return "I\n";
    }

    public static String status() {
        return "Q\n";
    }

    /** {@code R hz\n}, 1..maxRate (INFO's max_rate). */
    public static String rate(int hz, int maxRate) {
        check("rate", hz, 1, maxRate);
        return "R " + hz + "\n";
    }

    public static String timeout(int ms) {
        check("safety timeout (ms)", ms, TIMEOUT_MIN_MS, TIMEOUT_MAX_MS);
        return "T " + ms + "\n";
    }

    public static String deadband(int duty) {
        check("dead band", duty, 0, DEADBAND_MAX);
        return "D " + duty + "\n";
    }

    public static String streaming(boolean on) {
        return on ? "E 1\n" : "E 0\n";
    }

    private static void check(String what, int value, int lo, int hi) {
        if (value < lo || value > hi) {
            throw new IllegalArgumentException(what + " " + value + " is outside " + lo + ".." + hi);
        }
    }

    /** A parsed text line: its first word, its key=value fields, the rest of its words. */
    public static final class Message {
        public final String kind;
        public final String text;
        private final String[] words;
        private final Map<String, String> fields;

        Message(String text) {
            this.text = text;
            this.words = text.trim().split(" +");
            this.kind = words[0];
            Map<String, String> f = new LinkedHashMap<>();
            for (int i = 1; i < words.length; i++) {
                int eq = words[i].indexOf('=');
                if (eq > 0) {
                    f.put(words[i].substring(0, eq), words[i].substring(eq + 1));
                }
            }
            this.fields = Collections.unmodifiableMap(f);
        }

        /** All fields, in line order; unknown ones are kept (later firmware may add some). */
        public Map<String, String> fields() {
            return fields;
        }

        public String field(String key) {
            return fields.get(key);
        }

        /** A numeric field; throws with the line in the message when it is missing or not a number. */
        public double number(String key) {
            String v = fields.get(key);
            try {
                return Double.parseDouble(v);
            } catch (NullPointerException | NumberFormatException e) {
                throw new ProtocolException("field '" + key + "' missing or not a number in: " + text);
            }
        }

        public int integer(String key) {
            return (int) number(key);
        }

        /** The n-th word after the kind (OK's letter is word(0); ERR's code word(0), name word(1)). */
        public String word(int n) {
            return n + 1 < words.length ? words[n + 1] : "";
        }

        public boolean isOk() {
            return "OK".equals(kind);
        }

        public boolean isError() {
            return "ERR".equals(kind);
        }

        @Override
        public String toString() {
            return text;
        }
    }

    public static Message parse(String line) {
        return new Message(line);
    }
}
