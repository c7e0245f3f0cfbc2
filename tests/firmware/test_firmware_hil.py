"""The real firmware ELF on a simulated ATmega2560 (simavr), judged by its pins.

tests/firmware/hil/firmware_hil.c runs build/firmware/firmware.elf cycle by cycle and logs every
byte the UART sends, every ADC conversion start and the motor compare registers, stamped with the
CPU cycle. The native unit tests check the logic; these check what only the AVR build can show:
the 350 Hz schedule and its jitter on the real timer and ADC, the scan order, frames and replies
byte-exact on the wire, the PWM registers, the watchdog. Time is simulated cycles only: the
figures are deterministic.
"""
from __future__ import annotations

import os
import struct
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HIL = ROOT / "build" / "firmware-hil" / "firmware_hil"
ELF = ROOT / "build" / "firmware" / "firmware.elf"
STALL_ELF = ROOT / "build" / "firmware-stall" / "firmware.elf"
F_CPU = 16_000_000
PERIOD_TICKS_350 = 5714  # Timer1 ticks of 0.5 us, OCR1A = 5713


def crc16(data: bytes) -> int:
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


@dataclass
class Frame:
    cycle: int  # when its last byte left the UART
    seq: int
    t_us: int
    readings: tuple[int, ...]


@dataclass
class Run:
    lines: list[tuple[int, str]] = field(default_factory=list)  # (cycle of the '\n', text)
    frames: list[Frame] = field(default_factory=list)
    adc: list[tuple[int, int]] = field(default_factory=list)  # (cycle, channel) of conversion starts
    pwm: list[tuple[int, list[int]]] = field(default_factory=list)
    resets: list[int] = field(default_factory=list)
    bad_crc: int = 0
    cpu_load: float = 0.0  # share of cycles the CPU was awake

    def scan_starts(self) -> list[int]:
        """Cycles of the first conversion of each scan (channel 0 after channel 4)."""
        return [c for i, (c, ch) in enumerate(self.adc) if ch == 0 and (i == 0 or self.adc[i - 1][1] == 4)]

    def texts(self) -> list[str]:
        return [t for _, t in self.lines]


def run(elf: Path, seconds: float, script: list[tuple[float, str]] | None = None, tmp: Path | None = None,
        bootloader_clears_mcusr: bool = False) -> Run:
    """Run the ELF for `seconds` of simulated time; script entries are (time_s, bytes to send) or
    (time_s, None) to sample the PWM registers."""
    args = [str(HIL), str(elf), str(seconds)]
    if script:
        assert tmp is not None
        path = tmp / "script.txt"
        path.write_text("".join(f"{t} {'pwm' if b is None else b.encode('latin-1').hex()}\n" for t, b in script))
        args.append(str(path))
    env = dict(os.environ, HIL_BOOTLOADER_CLEARS_MCUSR="1" if bootloader_clears_mcusr else "0")
    out = subprocess.run(args, check=True, capture_output=True, text=True, timeout=120, env=env).stdout
    r = Run()
    stream: list[tuple[int, int]] = []
    for line in out.splitlines():
        kind, *rest = line.split()
        if kind == "U":
            stream.append((int(rest[0]), int(rest[1])))
        elif kind == "A":
            r.adc.append((int(rest[0]), int(rest[1])))
        elif kind == "P":
            r.pwm.append((int(rest[0]), [int(x) for x in rest[1:]]))
        elif kind == "R":
            r.resets.append(int(rest[0]))
        elif kind == "S":
            r.cpu_load = int(rest[0]) / int(rest[1])
    data = bytes(b for _, b in stream)
    i = 0
    while i < len(data):
        if data[i] == 0xA5:
            if len(data) - i < 19:
                break
            body = data[i + 1:i + 17]
            if crc16(body) != struct.unpack("<H", data[i + 17:i + 19])[0]:
                r.bad_crc += 1
            seq, t_us, *readings = struct.unpack("<HI5H", body)
            r.frames.append(Frame(stream[i + 18][0], seq, t_us, tuple(readings)))
            i += 19
        else:
            j = data.find(b"\n", i)
            if j < 0:
                break
            r.lines.append((stream[j][0], data[i:j].decode("ascii")))
            i = j + 1
    return r


@pytest.fixture(scope="module", autouse=True)
def built():
    subprocess.run(["make", "-s", "--no-print-directory", "firmware", "firmware-stall", "firmware-hil"], cwd=ROOT,
                   check=True, capture_output=True, text=True)


@pytest.fixture(scope="module")
def stream10() -> Run:
    return run(ELF, 10.0)


def test_boot_banner_and_info_come_first(stream10: Run):
    texts = stream10.texts()
    assert texts[0].startswith("BOOT glove fw=1.0.0 proto=1 reset=")
    assert texts[1] == ("INFO fw=1.0.0 proto=1 channels=5 motors=5 rate=350 max_rate=545 period_us=2857.0 "
                        "timeout_ms=250 deadband=0 streaming=1 baud=115200 frame_len=19")
    assert stream10.lines[1][0] < stream10.frames[0].cycle
    assert stream10.resets == []


def test_frames_are_complete_consecutive_and_exactly_timed(stream10: Run):
    frames = stream10.frames
    assert stream10.bad_crc == 0
    assert len(frames) >= 3495
    for n, f in enumerate(frames):
        assert f.seq == n
        assert f.t_us == n * PERIOD_TICKS_350 // 2
    # The host sees them at 350 Hz too: frame n leaves the UART a fixed time after its instant.
    lag = [f.cycle / 16 - f.t_us for f in frames[50:]]  # once BOOT and INFO are out
    assert max(lag) - min(lag) < 200  # us


def test_readings_are_the_pin_voltages(stream10: Run):
    # The probe drives channel c with (c + 1) * 700 mV plus 0..99 mV; 10-bit ADC on AVcc = 5 V.
    for f in stream10.frames:
        for c, value in enumerate(f.readings):
            low = (c + 1) * 700 * 1023 // 5000
            high = ((c + 1) * 700 + 99) * 1023 // 5000
            assert low <= value <= high, (f.seq, c, value)
    assert len({f.readings[0] for f in stream10.frames}) > 10  # they follow the input


def test_sample_rate_within_a_tenth_of_a_percent(stream10: Run):
    starts = stream10.scan_starts()
    assert len(starts) >= 3499
    rate = (len(starts) - 2) / ((starts[-1] - starts[1]) / F_CPU)
    print(f"\nsample rate {rate:.4f} Hz (set 350, timer 350.0175)")
    assert abs(rate - 350) / 350 < 0.001
    assert rate == pytest.approx(2e6 / PERIOD_TICKS_350, rel=1e-6)


def test_scan_start_jitter_within_10_us(stream10: Run):
    starts = stream10.scan_starts()[1:]  # the first is started by software at boot
    period = PERIOD_TICKS_350 * 8
    residual = [(c - starts[0]) - round((c - starts[0]) / period) * period for c in starts]
    spread_us = (max(residual) - min(residual)) / 16
    print(f"\nscan start jitter {spread_us:.2f} us peak to peak over {len(starts)} scans")
    assert spread_us <= 10


def test_each_scan_converts_every_channel_twice_in_order(stream10: Run):
    channels = [ch for _, ch in stream10.adc]
    whole = len(channels) // 10 * 10  # the run may end inside a scan
    assert whole >= 10 * 3499
    assert channels[:whole] == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4] * (whole // 10)
    # A scan ends well before the next instant (1.14 ms of 2.857 ms).
    starts = stream10.scan_starts()
    ends = [c for i, (c, ch) in enumerate(stream10.adc) if ch == 4 and i % 10 == 9]
    assert max(e - s for s, e in zip(starts, ends)) / 16 < 1300


def test_commands_on_the_wire(tmp_path: Path):
    script = [
        (0.3, "M 10 20 30 40 50\n"),
        (0.32, None),                    # pwm -> 10 20 30 40 50
        (0.62, None),                    # 300 ms later: safety timeout -> all 0
        (0.7, "D 30\nS 1 128\n"),
        (0.72, None),                    # 30 + 128 * 225 / 255 = 142 on motor 1
        (0.73, "X\n"),
        (0.75, None),
        (0.8, "Z\nM 1 2 3\n"),
        (0.9, "R 100\n"),
        (1.5, "Q\n"),
        (1.6, "E 0\n"),
    ]
    r = run(ELF, 2.0, script, tmp_path)
    texts = r.texts()[2:]
    assert texts[:3] == ["OK M", "OK D", "OK S"]
    assert texts[3:6] == ["OK X", "ERR 1 UNKNOWN", "ERR 2 SYNTAX"]
    assert texts[6] == "OK R"
    assert texts[7].startswith("STATUS frames=")
    status = dict(kv.split("=") for kv in texts[7].split()[1:])
    assert status["overruns"] == "0" and status["tx_dropped"] == "0"
    assert status["rx_rejected"] == str(len("Z") + len("M 1 2 3"))
    assert status["safety_trips"] == "1"
    assert texts[8] == "OK E"
    assert [p for _, p in r.pwm] == [[10, 20, 30, 40, 50], [0, 0, 0, 0, 0], [0, 142, 0, 0, 0], [0, 0, 0, 0, 0]]
    # R 100: after the reply, frames 10 ms apart; E 0: none after its reply.
    ok_r = next(c for c, t in r.lines if t == "OK R")
    after = [f for f in r.frames if f.cycle > ok_r + 19 * 1360 * 2]
    gaps = {b.t_us - a.t_us for a, b in zip(after, after[1:])}
    assert gaps == {10000}
    ok_e = next(c for c, t in r.lines if t == "OK E")
    assert all(f.cycle < ok_e + 19 * 1360 for f in r.frames)


def test_watchdog_resets_a_stalled_loop_and_the_banner_says_so(tmp_path: Path):
    # Motors running when the loop stalls (and a long safety timeout): the watchdog interrupt
    # switches them off 128 ms into the stall, before the reset.
    r = run(STALL_ELF, 2.0, [(0.3, "T 10000\nM 9 9 9 9 9\n"), (0.45, None), (0.64, None)], tmp_path)
    boots = [(c, t) for c, t in r.lines if t.startswith("BOOT")]
    assert len(boots) == 2, r.texts()
    assert "reset=WATCHDOG" not in boots[0][1]
    assert boots[1][1].endswith("reset=WATCHDOG")
    stall_ms = boots[1][0] / 16000
    print(f"\nstalled at 500 ms, watchdog reset banner at {stall_ms:.0f} ms")
    # The watchdog interrupt comes 128 ms into the stall (motors off, marker set), the reset 128 ms
    # later, and the banner within ~20 ms of the reset.
    assert 500 + 256 < stall_ms < 500 + 256 + 25
    # No frames during the stall; after the reset it streams again (and does not stall twice).
    assert [p for _, p in r.pwm] == [[9, 9, 9, 9, 9], [0, 0, 0, 0, 0]]
    second = [f for f in r.frames if f.cycle > boots[1][0]]
    assert second and second[0].seq == 0
    assert len(second) > 0.9 * 350 * (2.0 - stall_ms / 1000)


def test_highest_rate_with_a_busy_host(tmp_path: Path):
    """545 Hz (57 % of the link for frames alone at 350 Hz, 90 % here) while the host sends a motor
    command every 20 ms: every command answered, no frame dropped, no overrun, jitter still in bound."""
    script = [(0.05, "R 545\n")] + [(0.2 + 0.02 * k, f"M {k % 256} 1 2 3 4\n") for k in range(90)] + [(2.1, "Q\n")]
    r = run(ELF, 2.3, script, tmp_path)
    texts = r.texts()[2:]
    assert texts[0] == "OK R"
    assert texts[1:91] == ["OK M"] * 90
    status = dict(kv.split("=") for kv in texts[91].split()[1:])
    assert (status["overruns"], status["tx_dropped"], status["rx_rejected"]) == ("0", "0", "0")
    ok_r = next(c for c, t in r.lines if t == "OK R")
    after = [f for f in r.frames if f.cycle > ok_r + 19 * 1360 * 2]
    assert len(after) > 0.95 * 545 * 2.0
    assert {b.t_us - a.t_us for a, b in zip(after, after[1:])} == {1835}  # 3670 ticks
    assert {b.seq - a.seq for a, b in zip(after, after[1:])} == {1}
    starts = [c for c in r.scan_starts() if c > ok_r + 40000]
    period = 3670 * 8
    residual = [(c - starts[0]) - round((c - starts[0]) / period) * period for c in starts]
    spread_us = (max(residual) - min(residual)) / 16
    print(f"\n545 Hz with commands every 20 ms: jitter {spread_us:.2f} us p-p, CPU awake {100 * r.cpu_load:.1f} %")
    assert spread_us <= 10


def test_cpu_load_leaves_room(stream10: Run):
    print(f"\nCPU awake {100 * stream10.cpu_load:.1f} % of the time streaming at 350 Hz (idle sleep otherwise)")
    assert 0.01 < stream10.cpu_load < 0.5


def test_watchdog_reset_is_recognised_when_the_bootloader_clears_the_flags():
    """The Mega's stk500v2 bootloader zeroes MCUSR before the firmware runs; the watchdog interrupt's
    RAM marker still tells the next banner it was the watchdog, and a power-on stays UNKNOWN."""
    r = run(STALL_ELF, 1.5, bootloader_clears_mcusr=True)
    boots = [t for t in r.texts() if t.startswith("BOOT")]
    assert boots == ["BOOT glove fw=1.0.0 proto=1 reset=UNKNOWN", "BOOT glove fw=1.0.0 proto=1 reset=WATCHDOG"]
