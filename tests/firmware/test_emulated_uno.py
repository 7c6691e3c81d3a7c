"""The real firmware (.elf from avr-gcc) on an emulated ATmega328P, driven by our own driver
through the emulated UART. Widths and times are measured on the chip's emulated clock from the
pin edges and UART bytes the harness logs, and compared with what the host sent."""

from __future__ import annotations

import random
import statistics
import struct
import time

import pytest
import serial

from stewart_gui.core.boards import BoardDisconnected, BoardError, FirmwareBoard, PulseLimits
from stewart_gui.core.boards import protocol as p
from tests.firmware.emulated import CYCLES_PER_US, F_CPU_HZ, FIGURES, EmulatedUno, SimLog

WIDE = PulseLimits.uniform(500, 1500, 2500)  # the firmware's whole band
TOLERANCE_US = 8.0
EASE_US_PER_MS = 2.0  # the firmware's documented easing speed (README)
# PCA9685 datasheet 7.3.5: prescale = round(osc / (4096 × update rate)) − 1, at 25 MHz and 50 Hz.
PCA_OSC_HZ = 25_000_000
PCA_PRESCALE = round(PCA_OSC_HZ / (4096 * 50)) - 1


@pytest.fixture
def start_uno(avr_builds, stewart_sim, tmp_path):
    started: list[EmulatedUno] = []

    def start(backend: str = "pins", *args: str) -> EmulatedUno:
        elf = avr_builds / f"uno-{backend}" / "stewart_servo.elf"
        uno = EmulatedUno(stewart_sim, elf, tmp_path / f"sim{len(started)}.log", *args)
        started.append(uno)
        return uno

    yield start
    for uno in started:
        uno.stop()


def sent_pulses(log: SimLog) -> list[tuple[int, tuple[int, ...]]]:
    """(cycle the frame was complete, six widths) of every SET PULSES the firmware read."""
    return [
        (cycle, struct.unpack("<6H", msg.payload))
        for cycle, msg in log.frames_in()
        if msg.msg_type == p.MSG_SET_PULSES and len(msg.payload) == 12
    ]


def periods(log: SimLog) -> list[tuple[int, list[float]]]:
    """(cycle channel 0 rose, the six widths of that 20 ms frame) for every complete frame."""
    trains = [log.pulses(ch) for ch in range(6)]
    out = []
    for _k, first in enumerate(trains[0]):
        widths = []
        for ch in range(6):
            # channel ch rises when channel ch-1 falls, within the same frame
            match = [q for q in trains[ch] if 0 <= q.rise - first.rise < 16_000 * CYCLES_PER_US]
            if not match:
                break
            widths.append(match[0].width_us)
        if len(widths) == 6:
            out.append((first.rise, widths))
    return out


def match_periods(log: SimLog):
    """Each output frame against the command it shows: the newest one complete before the
    frame started, or the one before it (a command still being handled at that instant),
    unless the watchdog is easing them. Returns the per-channel errors in µs."""
    sent = sent_pulses(log)
    watchdog_cycles = 250 * 1000 * CYCLES_PER_US
    errors = []
    for rise, widths in periods(log):
        before = [(cycle, values) for cycle, values in sent if cycle < rise]
        assert before, "a pulse before any SET PULSES"
        if rise - before[-1][0] > watchdog_cycles:
            continue  # the host went quiet (after the stream, or a stall): easing, rightly
        candidates = [values for _, values in before[-2:]]
        best = min(candidates, key=lambda v: max(abs(w - x) for w, x in zip(widths, v)))
        errors.append([w - x for w, x in zip(widths, best)])
    return errors


def read_reply(raw: serial.Serial, msg_type: int, seq: int, timeout_s: float = 3.0) -> p.Message:
    dec = p.FrameDecoder()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for msg in dec.feed(raw.read(1)):
            if msg.msg_type == msg_type and msg.seq == seq:
                return msg
    raise AssertionError(f"no reply 0x{msg_type:02x} seq {seq}")


def stream(board: FirmwareBoard, frames: list[list[int]]) -> None:
    for values in frames:
        board.write_pulses(values)
    assert board.flush(timeout_s=2.0)


def test_streaming_at_full_rate_every_pulse_on_every_pin_is_what_was_sent(start_uno):
    uno = start_uno("pins")
    time.sleep(0.2)  # the chip runs, disarmed: nothing may move
    with serial.Serial(uno.pts, 115200, timeout=1) as raw:  # pulses before HELLO: refused
        raw.write(p.encode_pulses([1700] * 6, seq=7))
        ack = read_reply(raw, p.MSG_ACK, 7)
        assert p.parse_ack(ack.payload).errors == p.ERR_NOT_ARMED
    board = FirmwareBoard(uno.pts, limits=WIDE)
    info = board.connect()
    assert info.firmware == "stewart-servo 2.0" and info.protocol == p.PROTOCOL_VERSION
    extremes = [[500] * 6] * 40 + [[2500] * 6] * 40  # 40 frames: > 3 servo periods each
    varied = [[500 + (k * 53 + ch * 347) % 2001 for ch in range(6)] for k in range(520)]
    stream(board, extremes + varied)
    assert board.counters.sent == 600 and board.counters.acknowledged == 600
    assert board.counters.errors == 0
    board.close()
    log = uno.stop()

    hello_done = next(c for c, m in log.frames_in() if m.msg_type == p.MSG_HELLO)
    refused_at = sent_pulses(log)[0][0]
    first_accepted = next(c for c, _ in sent_pulses(log) if c > hello_done)
    assert refused_at < hello_done  # the SET PULSES before HELLO moved nothing:
    assert log.first_edge() is not None and log.first_edge() > first_accepted
    errors = match_periods(log)
    assert len(errors) >= 40  # 600 frames at line rate: about a second, 50 servo frames
    worst = max(abs(e) for row in errors for e in row)
    widths = {round(w) for _, row in periods(log) for w in row}
    FIGURES.append(f"pins: {len(errors)} servo frames, worst pulse error {worst:.2f} µs")
    assert worst <= TOLERANCE_US
    assert {500, 2500} <= {round(w / 10) * 10 for w in widths}  # both ends of the band shown


def test_600_frames_back_to_back_all_acknowledged_at_line_rate(start_uno):
    uno = start_uno("pins")
    # 32 frames may await their ACK (the default is 8): the host keeps the emulated line busy
    # through its own scheduling stalls on a loaded machine, so the firmware's rate is measured.
    with FirmwareBoard(uno.pts, limits=WIDE, window=32) as board:
        errors_at_connect = board.counters.errors  # e.g. half a boot announcement drained
        stream(board, [[1000 + (k % 50) * 20] * 6 for k in range(600)])
        assert board.counters.acknowledged == 600
        assert board.counters.errors == errors_at_connect
    log = uno.stop()
    frames = [(c, m) for c, m in log.frames_in() if m.msg_type == p.MSG_SET_PULSES]
    acks = [
        (c, m)
        for c, m in log.frames_out()
        if m.msg_type == p.MSG_ACK and p.parse_ack(m.payload).acked_type == p.MSG_SET_PULSES
    ]
    assert len(frames) == 600 and len(acks) == 600
    first_byte = next(c for c, _ in log.rx if c > frames[0][0] - 20 * 1360)  # ~ its first byte
    seconds = (acks[-1][0] - first_byte) / F_CPU_HZ
    rate = 600 / seconds
    line_rate = 16e6 / (8 * 17 * 10) / 19  # UBRR 16, U2X: 117 647 baud, 10 bits, 19 bytes
    FIGURES.append(f"600 frames acknowledged in {seconds * 1000:.0f} emulated ms: {rate:.0f}/s")
    assert rate >= 560 and rate <= line_rate * 1.001


def wait_for_neutral(board: FirmwareBoard, timeout_s: float = 20.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        status = board.read_status()  # GET STATUS does not feed the watchdog
        if status.board["watchdog_tripped"] and status.outputs_us == (1500,) * 6:
            return status
        time.sleep(0.05)
    raise AssertionError("the servos never reached neutral")


def easing_start_ms(
    log: SimLog, after_cycle: int, before_cycle: int, held: list[int], neutral: int = 1500
) -> float:
    """When the easing toward neutral began, from the eased pulses: each width on the ramp
    (EASE_US_PER_MS) says how long before its frame the ramp started. Emulated ms."""
    starts = []
    for rise, widths in periods(log):
        if not after_cycle < rise < before_cycle:
            continue
        for w, h in zip(widths, held):
            moved = abs(w - h)
            if TOLERANCE_US < moved < abs(h - neutral) - TOLERANCE_US:  # on the ramp
                starts.append(rise / CYCLES_PER_US / 1000 - moved / EASE_US_PER_MS)
    assert len(starts) >= 6, "no eased pulses seen"
    return statistics.median(starts)


def test_watchdog_eases_250_ms_after_the_last_frame_and_after_set_watchdog(start_uno):
    uno = start_uno("pins")
    held = [1000, 2000, 1100, 1900, 1200, 1800]
    with FirmwareBoard(uno.pts) as board:
        stream(board, [held] * 30)
        # silence: the watchdog trips and the servos ease to neutral (polled: the emulation
        # may run slower than real time on a loaded machine; its own clock is what counts)
        status = wait_for_neutral(board)
        assert status.board["watchdog_trips"] == 1
    with FirmwareBoard(uno.pts, watchdog_ms=100) as board:  # SET WATCHDOG at connect
        assert board.info.watchdog_ms == 100
        stream(board, [held] * 30)
        assert wait_for_neutral(board).board["watchdog_trips"] == 2
        time.sleep(0.1)  # a few servo frames at neutral
    log = uno.stop()
    pulses = sent_pulses(log)
    last_of_first = pulses[29][0]
    last_of_second = pulses[-1][0]
    first_of_second = pulses[30][0]
    first = easing_start_ms(log, last_of_first, first_of_second, held)
    first -= last_of_first / F_CPU_HZ * 1000
    second = easing_start_ms(log, last_of_second, log.end, held)
    second -= last_of_second / F_CPU_HZ * 1000
    FIGURES.append(f"easing began {first:.1f} ms (250 ms watchdog), {second:.1f} ms (100 ms) after")
    assert abs(first - 250) <= 5 and abs(second - 100) <= 5
    # after easing, neutral on every pin
    assert all(abs(w - 1500) <= TOLERANCE_US for w in periods(log)[-1][1])


def test_garbage_on_the_line_moves_nothing_and_costs_no_frame(start_uno):
    uno = start_uno("pins")
    rng = random.Random(12)
    garbage = bytes(rng.randrange(256) for _ in range(400))
    bad_crc = bytearray(p.encode_pulses([2400] * 6, seq=5))
    bad_crc[5] ^= 0x40
    with serial.Serial(uno.pts, 115200, timeout=1) as raw:
        raw.write(garbage + bytes(bad_crc) + b"\x00" + garbage[:30])
        raw.flush()
        time.sleep(0.2)
    with FirmwareBoard(uno.pts, limits=WIDE) as board:
        for k in range(20):
            board.write_pulses([1400 + k] * 6)
            board._write(garbage[k * 10 : k * 10 + 10] + b"\x00")  # noise between frames
        assert board.flush(timeout_s=2.0)
        assert board.counters.acknowledged == 20
        status = board.read_status().board
        assert status["frames_bad"] + status["frames_bad_crc"] > 0
    log = uno.stop()
    first_good = sent_pulses(log)[0][0]
    assert log.first_edge() > first_good  # no garbage ever reached a pin
    assert max(abs(e) for row in match_periods(log) for e in row) <= TOLERANCE_US
    assert {v for row in (vals for _, vals in sent_pulses(log)) for v in row} <= set(
        range(1400, 1420)
    )


# ---- the PCA9685 backend ---------------------------------------------------------------


def pca_ticks(pulse_us: float) -> int:
    """Datasheet: one tick lasts (prescale + 1) / osc; the firmware rounds to the nearest."""
    return round(pulse_us * PCA_OSC_HZ / (1e6 * (PCA_PRESCALE + 1)))


def settled(log: SimLog) -> int:
    """A cycle well after the last SET PULSES reached the chip, before the watchdog eases."""
    return sent_pulses(log)[-1][0] + 50 * 1000 * CYCLES_PER_US


def channel_regs(regs: dict[int, int], ch: int) -> tuple[int, int]:
    base = 0x06 + 4 * ch
    return regs[base] | regs[base + 1] << 8, regs[base + 2] | regs[base + 3] << 8


def test_pca9685_registers_get_the_datasheet_counts(start_uno):
    uno = start_uno("pca9685")
    time.sleep(0.2)
    frames = [[600 + 300 * ch + 3 * k for ch in range(6)] for k in range(60)]
    with FirmwareBoard(uno.pts, limits=WIDE) as board:
        stream(board, frames)
        assert board.counters.acknowledged == 60
        assert not board.read_status().board["faults"]
    log = uno.stop()
    first = sent_pulses(log)[0][0]
    before = log.registers(until=first)
    for ch in range(6):  # before the first SET PULSES: every channel fully off
        assert channel_regs(before, ch)[1] & 0x1000
    regs = log.registers(until=settled(log))
    assert regs[0xFE] == PCA_PRESCALE == 121
    assert regs[0x00] & 0x20 and not regs[0x00] & 0x10  # auto-increment on, awake
    assert regs[0x01] & 0x04  # totem-pole outputs
    for ch, value in enumerate(frames[-1]):
        on, off = channel_regs(regs, ch)
        assert on == 0 and off == pca_ticks(value)
        width_us = off * (PCA_PRESCALE + 1) / PCA_OSC_HZ * 1e6  # what the chip would output
        assert abs(width_us - value) <= TOLERANCE_US
    # every command reached the chip: one LED0..LED5 burst per frame, in order
    off0 = [v for _, reg, v in log.writes if reg == 0x08]  # LED0_OFF_L
    assert len(off0) >= len(frames) + 1  # + the "all off" at set-up


def test_missing_pca9685_is_reported_and_connect_refuses(start_uno):
    uno = start_uno("pca9685", "--no-pca9685")
    board = FirmwareBoard(uno.pts, hello_timeout_s=2.0)
    with pytest.raises(BoardError, match="servo driver not found on I2C at 0x40"):
        board.connect()
    assert not board.connected
    with serial.Serial(uno.pts, 115200, timeout=1) as raw:
        raw.write(p.encode_get_status(3))
        status = read_reply(raw, p.MSG_STATUS, 3)
        raw.write(p.encode_hello(4))
        hello = read_reply(raw, p.MSG_HELLO_REPLY, 4)
    assert p.parse_status(status.payload).flags & p.FLAG_DRIVER_MISSING
    assert p.parse_hello_reply(hello.payload).flags & p.FLAG_DRIVER_MISSING
    log = uno.stop()
    assert log.first_edge() is None and not log.writes


def test_pca9685_unplugged_mid_session_is_not_found_until_plugged_back(start_uno):
    uno = start_uno("pca9685")
    board = FirmwareBoard(uno.pts, limits=WIDE)
    board.connect()
    stream(board, [[1200] * 6] * 10)
    uno.remove_pca9685()
    with pytest.raises(BoardDisconnected, match="servo driver stopped taking pulses"):
        for k in range(400):
            board.write_pulses([1300 + k % 100] * 6)
    with pytest.raises(BoardError, match="servo driver not found on I2C at 0x40"):
        FirmwareBoard(uno.pts, limits=WIDE).connect()
    uno.insert_pca9685()  # power-on state: the firmware must set it up again
    deadline = time.monotonic() + 5
    while True:
        board = FirmwareBoard(uno.pts, limits=WIDE)
        try:
            board.connect()
            break
        except BoardError:
            assert time.monotonic() < deadline, "never found again"
            time.sleep(0.1)
    stream(board, [[1600] * 6] * 10)
    board.close()
    log = uno.stop()
    regs = log.registers(until=settled(log))
    assert regs[0xFE] == PCA_PRESCALE and not regs[0x00] & 0x10  # set up again after power-on
    assert all(channel_regs(regs, ch) == (0, pca_ticks(1600)) for ch in range(6))


def test_stuck_i2c_bus_times_out_is_reported_and_recovers(start_uno):
    uno = start_uno("pca9685")
    board = FirmwareBoard(uno.pts, limits=WIDE)
    board.connect()
    stream(board, [[1200] * 6] * 10)
    uno.hold_bus()
    with pytest.raises(BoardDisconnected, match="servo driver stopped taking pulses"):
        for k in range(400):  # the board keeps answering: every frame is acknowledged
            board.write_pulses([1300 + k % 100] * 6)
    assert board.board_errors["driver_faults"] >= 1 and not board.connected
    with pytest.raises(BoardError, match="timed out"):
        FirmwareBoard(uno.pts, limits=WIDE).connect()
    uno.release_bus()
    deadline = time.monotonic() + 5
    while True:  # the firmware sets the chip up again within its retry time (0.5 s)
        board = FirmwareBoard(uno.pts, limits=WIDE)
        try:
            board.connect()
            break
        except BoardError:
            assert time.monotonic() < deadline, "never recovered"
            time.sleep(0.1)
    stream(board, [[1700] * 6] * 10)
    assert not board.read_status().board["faults"]
    board.close()
    log = uno.stop()
    held_at = next(c for c, on in log.holds if on)
    assert any(c > held_at for c, _ in log.tx)  # it kept answering while the bus was held
    regs = log.registers(until=settled(log))
    assert all(channel_regs(regs, ch) == (0, pca_ticks(1700)) for ch in range(6))
