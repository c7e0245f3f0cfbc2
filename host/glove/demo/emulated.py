"""The emulated glove for the demo: the real firmware ELF in simavr, a GloveClient on its port,
a lock-step clock for the teleoperation loop, and the operator's fingers on the flex pins.

The emulator is reached only through its serial port (by the GloveClient, exactly as a real glove
is) and its control API (advance, set_flex, pwm, trace). Lock step: each control tick advances the
simulated board by exactly one control period; the clock then knows, from the firmware's own UART
output in the trace, which frames are complete on the wire, and the teleoperation loop blocks until
the client has them. Every latency reported here is measured on that trace in simulated CPU cycles,
so it does not depend on how busy the machine is.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from emulator import Emulator, signals
from emulator.signals import FlexSensor, Operator
from emulator.trace import PWM, RX, TIMER1, TX

from glove.calibration import Calibration
from glove.client import ClientConfig, GloveClient
from glove.protocol import FrameDecoder

from .operator import HandEvent, OperatorStyle

CHANNELS = 5


@dataclass
class LinkTiming:
    """Per-frame and per-tick timing gathered from the trace (simulated seconds)."""

    frame_seq: list = field(default_factory=list)       # frames complete on the wire, in order
    frame_sampled: list = field(default_factory=list)   # Timer1 interrupt that started its scan
    frame_done: list = field(default_factory=list)      # its last stop bit left the UART
    tick_time: list = field(default_factory=list)       # simulated time at the end of each tick
    tick_newest: list = field(default_factory=list)     # newest complete frame's seq at that tick
    pwm_events: list = field(default_factory=list)      # (time, motor, duty)
    rx_line_ends: list = field(default_factory=list)    # time a host command line was complete


class LockStepClock:
    """A ControlClock (glove.teleop) that advances the emulator one control period per tick."""

    def __init__(self, emu: Emulator, period_s: float) -> None:
        self.emu = emu
        self.period_ms = period_s * 1000.0
        self._decoder = FrameDecoder()
        self._timer1: list[float] = []
        self.timing = LinkTiming()
        self.hooks: list = []          # callables(sim_time) run before each advance
        emu.start_trace([TX, RX, PWM, TIMER1])
        emu.take_trace()               # forget what happened before

    def tick(self) -> int | None:
        for hook in self.hooks:
            hook(self.emu.time_s)
        self.emu.advance(self.period_ms)
        tr = self.emu.take_trace()
        f = self.emu.frequency
        t1 = tr.of(TIMER1)["cycle"] / f
        self._timer1.extend(t1.tolist())
        tx = tr.of(TX)
        cpb = self.emu.counters().cycles_per_byte if len(tx) else 0
        data = tx["value"].astype(np.uint8).tobytes()
        timing = self.timing
        if data:
            # A frame is complete when its last byte's stop bit is out; decode incrementally.
            ends = (tx["cycle"].astype(np.int64) + cpb) / f
            # feed byte by byte only as much as needed: decode the chunk, then attribute each frame
            # to the end time of its last byte by counting bytes consumed
            out = self._decoder.feed(data)
            n = len(out)
            if n:
                # the last frame of the chunk ends at or before the chunk's last byte; frames end
                # 19 bytes apart when back to back: a close bound, exact for the newest frame
                last_end = ends[-1]
                for k in range(n):
                    seq = int(out.seq[k])
                    done = last_end if k == n - 1 else ends[max(0, len(ends) - 19 * (n - 1 - k) - 1)]
                    timing.frame_seq.append(seq)
                    timing.frame_done.append(float(done))
                    timing.frame_sampled.append(self._sample_time(done))
        rx = tr.of(RX)
        timing.rx_line_ends.extend((rx["cycle"][rx["value"] == 0x0A] / f).tolist())
        for e in tr.of(PWM):
            timing.pwm_events.append((float(e["cycle"] / f), int(e["ch"]), int(e["value"])))
        timing.tick_time.append(self.emu.time_s)
        newest = timing.frame_seq[-1] if timing.frame_seq else None
        timing.tick_newest.append(-1 if newest is None else newest)
        return newest

    def _sample_time(self, done: float) -> float:
        """The Timer1 interrupt (scan start) that produced a frame completed at `done`."""
        t = np.asarray(self._timer1)
        before = t[t <= done - 0.0003]   # a scan takes ~0.5 ms before anything is sent
        if len(self._timer1) > 64:
            del self._timer1[:-32]
        return float(before[-1]) if len(before) else float("nan")


class EmulatedHand:
    """The operator's fingers on the emulated flex pins, driven by a ScriptedOperator's hand events.

    Closing uses the emulator's closed-loop `Operator` finger model: it reads its motor's PWM (the
    force feedback coming back through the firmware) and, if it can feel (`feels=True`), stops
    closing once the vibration has lasted its reaction time. Opening is a ramp back to open.
    """

    FINGERS_CLOSING = (0, 1, 2, 3, 4)   # the ring finger closes with the others (it drives no joint)

    def __init__(self, emu: Emulator, style: OperatorStyle = OperatorStyle(), feels: bool = True,
                 sensor: FlexSensor = FlexSensor(), feel_threshold: int = 40, reaction_s: float = 0.08,
                 seed: int | None = None) -> None:
        self.emu, self.style, self.feels, self.sensor = emu, style, feels, sensor
        self.feel_threshold, self.reaction_s = feel_threshold, reaction_s
        rng = np.random.default_rng(seed)
        # people do not close all fingers at the same instant or speed
        self._delay = rng.uniform(0.0, 0.06, CHANNELS) if seed is not None else np.zeros(CHANNELS)
        self._speed = rng.uniform(0.9, 1.1, CHANNELS) if seed is not None else np.ones(CHANNELS)
        self.events: list[HandEvent] = []
        self.t0 = 0.0
        self.fingers: dict[int, Operator] = {}
        self.open_all()

    def open_all(self) -> None:
        for ch in range(CHANNELS):
            self.emu.set_flex(ch, signals.Constant(float(self.sensor.mv(0.0))))

    def schedule(self, events: list[HandEvent], t0_robot: float, t0_sim: float) -> None:
        """Play these events; robot time t0_robot corresponds to simulated board time t0_sim."""
        self.events = sorted(events, key=lambda e: e.t)
        self._offset = t0_sim - t0_robot
        self._next = 0

    def __call__(self, sim_time: float) -> None:
        """A LockStepClock hook: start the events that are due."""
        while self._next < len(self.events) and self.events[self._next].t + self._offset <= sim_time + 1e-9:
            ev = self.events[self._next]
            self._next += 1
            if ev.action == "close":
                self._close()
            elif ev.action == "open":
                self._open()

    def _close(self) -> None:
        self.fingers = {}
        for ch in self.FINGERS_CLOSING:
            op = Operator(sensor=self.sensor, open_flexion=0.0, closed_flexion=self.style.closed_flexion,
                          close_time_s=self.style.close_time_s * self._speed[ch], delay_s=float(self._delay[ch]),
                          feel_threshold=self.feel_threshold if self.feels else 256,
                          reaction_s=self.reaction_s)
            self.fingers[ch] = op
            self.emu.set_flex(ch, op)

    def _open(self) -> None:
        for ch in range(CHANNELS):
            now = self.emu.flex_mv(ch)
            self.emu.set_flex(ch, signals.Ramp(now, float(self.sensor.mv(0.0)), self.style.open_time_s))

    def stopped_flexion(self) -> dict[int, float]:
        """Where each closing finger ended (sensor flexion), and whether it stopped on feeling."""
        return {ch: op.flexion for ch, op in self.fingers.items()}


class EmulatedGlove:
    """Start the emulator with the real ELF and connect a GloveClient to it, like a plugged-in glove."""

    def __init__(self, elf: str | Path | None = None, client_config: ClientConfig | None = None) -> None:
        self.emu = Emulator(elf)
        try:
            self.emu.run(speed=float("inf"))      # boot and handshake need the board running
            self.client = GloveClient(self.emu.port, client_config or ClientConfig(reply_timeout_s=5.0, coalesce_s=0.0))
            self.emu.pause()                      # from here on: lock step
        except BaseException:
            self.emu.close()
            raise

    def clock(self, period_s: float) -> LockStepClock:
        return LockStepClock(self.emu, period_s)

    def calibrate(self, sensor: FlexSensor = FlexSensor(), seconds: float = 1.2) -> Calibration:
        """The calibration a person does (flex every finger fully, then hold the hand open), with
        ramps on the pins; lock-stepped, reading the samples through the client."""
        emu, sub = self.emu, self.client.subscribe()
        try:
            up = seconds * 0.4
            for ch in range(CHANNELS):
                emu.set_flex(ch, signals.Ramp(float(sensor.mv(0.0)), float(sensor.mv(1.0)), up)
                             + signals.Ramp(0.0, float(sensor.mv(0.0) - sensor.mv(1.0)), up, delay_s=up * 1.1))
            flexing = []
            for _ in range(int(seconds * 200)):
                emu.advance(5)
                flexing.append(sub.get(timeout=0.0).readings)
            for ch in range(CHANNELS):
                emu.set_flex(ch, signals.Constant(float(sensor.mv(0.0))))
            rest = []
            for _ in range(60):
                emu.advance(5)
                rest.append(sub.get(timeout=0.0).readings)
            # what is still in flight arrives with the next advance
            emu.advance(5)
            rest.append(sub.get(timeout=1.0).readings)
        finally:
            sub.close()
        device = {"firmware": self.client.info.firmware, "port": self.client.port, "emulated": True}
        return Calibration.from_samples(np.concatenate(flexing), np.concatenate(rest)[-40:], device=device)

    def close(self) -> None:
        try:
            if not self.emu.running:
                self.emu.run(speed=float("inf"))   # the client's goodbye (motors off) needs replies
            self.client.close()
        finally:
            self.emu.close()

    def __enter__(self) -> "EmulatedGlove":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
