package org.glove.client;

import java.util.Arrays;

/** One decoded sample frame exactly as the device sent it (docs/protocol.md section 2.1). */
public final class Frame {
    /** Sequence number, 0..65535: +1 per sampling instant, wraps. */
    public final int seq;
    /** Device time of the scan start, microseconds since boot, 0..2^32-1 (wraps after 71.6 min). */
    public final long tUs;
    private final int[] readings;

    public Frame(int seq, long tUs, int[] readings) {
        this.seq = seq;
        this.tUs = tUs;
        this.readings = readings.clone();
    }

    /** The five ADC readings 0..1023, thumb (0) to little finger (4); a copy. */
    public int[] readings() {
        return readings.clone();
    }

    public int reading(int channel) {
        return readings[channel];
    }

    @Override
    public boolean equals(Object o) {
        if (!(o instanceof Frame)) {
            return false;
        }
        Frame f = (Frame) o;
        return seq == f.seq && tUs == f.tUs && Arrays.equals(readings, f.readings);
    }

    @Override
    public int hashCode() {
        return 31 * (31 * seq + Long.hashCode(tUs)) + Arrays.hashCode(readings);
    }

    @Override
    public String toString() {
        return "Frame(seq=" + seq + ", t_us=" + tUs + ", readings=" + Arrays.toString(readings) + ")";
    }
}
