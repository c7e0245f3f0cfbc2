package org.glove.client;

/**
 * One sample as the client delivers it: the frame's fields plus the device time in seconds,
 * unwrapped across the 71.6-minute wrap of t_us (the host's arrival time is no clock: the USB
 * bridge delivers bytes in bursts).
 */
public final class Sample {
    public final int seq;
    public final long tUs;
    /** Device time since boot in seconds, t_us unwrapped. */
    public final double timeSeconds;
    /** Frames missing (by seq) just before this one: 0 in a healthy stream. */
    public final int lostBefore;
    private final Frame frame;

    Sample(Frame frame, double timeSeconds, int lostBefore) {
        this.frame = frame;
        this.seq = frame.seq;
        this.tUs = frame.tUs;
        this.timeSeconds = timeSeconds;
        this.lostBefore = lostBefore;
    }

    /** The five readings 0..1023, thumb (0) to little (4); a copy. */
    public int[] readings() {
        return frame.readings();
    }

    public int reading(int channel) {
        return frame.reading(channel);
    }

    public Frame frame() {
        return frame;
    }

    @Override
    public String toString() {
        return "Sample(t=" + timeSeconds + " s, " + frame + ")";
    }
}
