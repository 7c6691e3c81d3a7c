"""Byte-exact encodings against the board makers' published formats, and the frame codec."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from stewart_gui.core.boards import (
    PulseLimits,
    board_kinds,
    maestro,
    open_board,
    protocol,
    register_board,
    ssc32,
)

# -- Pololu Maestro (User's Guide, section 5.e "Serial Servo Commands") -----------------------


def test_maestro_set_multiple_targets_matches_the_users_guide_example():
    # "to set channel 3 to 0 (off) and channel 4 to 6000 (neutral): 0x9F, 0x02, 0x03, 0x00,
    # 0x00, 0x70, 0x2E"
    assert maestro.encode_pulses([0, 1500], first_channel=3) == bytes(
        [0x9F, 0x02, 0x03, 0x00, 0x00, 0x70, 0x2E]
    )


def test_maestro_set_target_matches_the_users_guide_example():
    # "channel 2 ... 1500 µs (1500×4 = 6000): 0x84, 0x02, 0x70, 0x2E"
    assert maestro.encode_pulses([1500], first_channel=2, set_multiple=False) == bytes(
        [0x84, 0x02, 0x70, 0x2E]
    )


def test_maestro_six_servos_quarter_microseconds():
    # 1000.25 µs = 4001 quarter-µs = 0b0011111_0100001 -> low 0x21, high 0x1F.
    frame = maestro.encode_pulses([1000.25, 1500, 1500, 1500, 1500, 2000])
    assert frame[:3] == bytes([0x9F, 6, 0])
    assert frame[3:5] == bytes([0x21, 0x1F])
    assert frame[-2:] == bytes([8000 & 0x7F, 8000 >> 7])
    assert len(frame) == 3 + 2 * 6 and all(b < 0x80 for b in frame[1:])  # data bytes MSB clear


def test_maestro_get_errors_bits_named_as_the_guide_lists_them():
    assert maestro.decode_errors(bytes([0x20, 0x00])) == ["serial timeout"]
    assert maestro.decode_errors(bytes([0x01, 0x01])) == ["serial signal", "script program counter"]


def test_maestro_refuses_unrepresentable_targets():
    with pytest.raises(ValueError):
        maestro.encode_pulses([4096.0])  # past 14 bits of quarter-µs
    with pytest.raises(ValueError):
        maestro.encode_pulses([1500] * 6, first_channel=20)


# -- Lynxmotion SSC-32 (manual: "#<ch> P<pw> ... T<time> <cr>") --------------------------------


def test_ssc32_group_move_matches_the_manual_example():
    # The manual's group move "#5 P1600 #10 P750 T2500 <cr>", its spaces only for reading.
    assert (
        ssc32.encode_pulses([1600, 750], channels=[5, 10], time_ms=2500) == b"#5P1600#10P750T2500\r"
    )


def test_ssc32_six_servos_is_46_bytes():
    frame = ssc32.encode_pulses([1500] * 6)
    assert frame == b"#0P1500#1P1500#2P1500#3P1500#4P1500#5P1500T20\r"
    assert len(frame) == 46  # about 250 moves/s at 115200 baud, 21/s at 9600
    assert (
        ssc32.encode_pulses([1500.4, 1499.6], channels=[0, 1], time_ms=None) == b"#0P1500#1P1500\r"
    )


@pytest.mark.parametrize("bad", [[499] * 6, [2501] * 6, [math.nan] * 6])
def test_ssc32_refuses_pulses_outside_its_range(bad):
    with pytest.raises(ValueError):
        ssc32.encode_pulses(bad)


# -- our firmware (firmware/README.md) ---------------------------------------------------------


def crc_ccitt_false(data: bytes) -> int:
    """The CRC written out from its definition, independent of the `crc` package."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def test_set_pulses_frame_byte_by_byte():
    raw = bytes([0x02, 0x03]) + bytes([0xDC, 0x05]) * 6  # type, seq, 6 × 1500 little-endian
    crc = crc_ccitt_false(raw)
    body = raw + bytes([crc & 0xFF, crc >> 8])
    assert 0 not in body  # so COBS is one code byte (length + 1) and the bytes themselves
    expected = bytes([0x00, len(body) + 1]) + body + bytes([0x00])
    assert protocol.encode_pulses([1500] * 6, seq=3) == expected
    assert len(expected) == 19  # 606 updates/s at 115200 baud (8N1)


def test_zero_bytes_are_stuffed():
    frame = protocol.encode_pulses([1536, 1500, 1500, 1500, 1500, 1500], seq=0)  # 0x0600
    assert frame[0] == 0 and frame[-1] == 0 and 0 not in frame[1:-1]
    assert protocol.decode_all(frame)[0].payload[:2] == bytes([0x00, 0x06])


@given(st.lists(st.integers(500, 2500), min_size=6, max_size=6), st.integers(0, 255))
def test_encode_decode_round_trip(pulses, seq):
    (msg,) = protocol.decode_all(protocol.encode_pulses(pulses, seq))
    assert (msg.msg_type, msg.seq) == (protocol.MSG_SET_PULSES, seq)
    assert [int.from_bytes(msg.payload[i : i + 2], "little") for i in range(0, 12, 2)] == pulses


@given(st.binary(max_size=200), st.integers(0, 18 * 8 - 1))
def test_decoder_resyncs_after_garbage_and_rejects_a_flipped_bit(garbage, bit):
    good = protocol.encode_pulses([1234] * 6, seq=9)
    flipped = bytearray(protocol.encode_pulses([1600] * 6, seq=8))
    flipped[1 + bit // 8] ^= 1 << (bit % 8)
    dec = protocol.FrameDecoder()
    msgs = dec.feed(garbage) + dec.feed(bytes(flipped)) + dec.feed(good)
    assert msgs[-1].seq == 9
    assert all(m.seq != 8 for m in msgs)


def test_encoder_refuses_bad_input():
    with pytest.raises(ValueError):
        protocol.encode_pulses([1500] * 5)
    with pytest.raises(ValueError):
        protocol.encode_pulses([1500] * 5 + [math.nan])
    with pytest.raises(ValueError):
        protocol.encode_pulses([1500] * 5 + [2600])


# -- limits and the registry ------------------------------------------------------------------


def test_limits_clamp_and_count():
    limits = PulseLimits((1100,) * 6, (1450,) * 6, (1900,) * 6)
    out, n = limits.clamp([1000, 1500, 2000, math.nan, 1100, 1900])
    assert out == [1100, 1500, 1900, 1450, 1100, 1900] and n == 3
    with pytest.raises(ValueError):
        PulseLimits.uniform(1600, 1500, 2000)
    with pytest.raises(ValueError):
        limits.clamp([1500] * 7)


def test_every_driver_encodes_clamped_pulses_without_io():
    limits = PulseLimits.uniform(1000, 1500, 2000)
    for kind, expected in [
        ("maestro", maestro.encode_pulses([1000, 2000] + [1500] * 4)),
        ("ssc32", ssc32.encode_pulses([1000, 2000] + [1500] * 4)),
    ]:
        board = open_board(kind, "loop://", limits=limits)
        assert board.encode_pulses([10, 9000] + [1500] * 4) == expected
        assert board.encode_pulses(np.array([10.0, 9000.0] + [1500.0] * 4)) == expected
        assert not board.connected


def test_registry_is_extendable_and_names_unknown_kinds():
    assert {"firmware", "maestro", "ssc32"} <= set(board_kinds())
    made = []
    register_board("test-kind", lambda port, baud, **kw: made.append((port, baud, kw)) or "b")
    try:
        assert open_board("test-kind", "sim://", 9600, seed=1) == "b"
        assert made == [("sim://", 9600, {"seed": 1})]
    finally:
        from stewart_gui.core.boards import BOARDS

        BOARDS.unregister("test-kind")
    with pytest.raises(ValueError, match="unknown board kind 'nope'"):
        open_board("nope", "loop://")
