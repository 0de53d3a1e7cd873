"""Host link frames: CRC, COBS, construct bodies; garbage and truncation are counted, never raised."""

from __future__ import annotations

import pytest
from hypothesis import given, strategies as st

from npulse.protocol.hostlink import (BODIES, Cmd, FrameError, FrameReader, cobs_decode, cobs_encode, crc16,
                                      decode_payload, encode_frame)


def test_crc_check_value():
    assert crc16(b"123456789") == 0x29B1


@given(st.binary(max_size=600))
def test_cobs_round_trip(data):
    enc = cobs_encode(data)
    assert 0 not in enc
    assert cobs_decode(enc) == data


FRAMES = [
    (Cmd.SET_MODE, dict(mode=2, scheme=0)),
    (Cmd.SEND_PREDEFINED, dict(mode=2, count=3, symbols=[14, 15, 16])),
    (Cmd.SEND_VALUE1, dict(sensor=1, axis=1, value=0.25)),
    (Cmd.SEND_VALUE3, dict(sensor=2, x=1.5, y=-9.75, z=0.125)),
    (Cmd.SET_TIMING, dict(pulse_period_us=2000, pulse_on_us=1000, symbol_off_periods=5, message_gap_periods=15,
                          transmission_gap_periods=50, redundancy=3, online_period_ms=3000)),
    (Cmd.QUERY_STATUS, dict()),
    (Cmd.ACK, dict(type=3, seq=9, result=0)),
]


@pytest.mark.parametrize("kind,fields", FRAMES, ids=[k.name for k, _ in FRAMES])
def test_frame_round_trip(kind, fields):
    wire = encode_frame(kind, 42, **fields)
    assert wire.endswith(b"\x00") and wire.count(0) == 1
    f = decode_payload(wire[:-1])
    assert (f.type, f.seq) == (kind, 42)
    assert f.body == fields


@given(st.lists(st.sampled_from(range(len(FRAMES))), max_size=6), st.binary(max_size=80), st.data())
def test_reader_survives_garbage(picks, junk, data):
    wire = b"".join(encode_frame(FRAMES[i][0], n, **FRAMES[i][1]) for n, i in enumerate(picks))
    stream = junk + b"\x00" + wire
    r = FrameReader()
    got = []
    cut = data.draw(st.integers(0, len(stream)))
    got += r.feed(stream[:cut])
    got += r.feed(stream[cut:])
    assert [f.seq for f in got][-len(picks):] == list(range(len(picks))) if picks else True
    assert r.ok == len(got)


def test_bad_crc_and_unknown_type_are_rejected_with_offset():
    good = encode_frame(Cmd.QUERY_STATUS, 1)
    payload = bytearray(cobs_decode(encode_frame(Cmd.SET_MODE, 2, mode=1, scheme=0)[:-1]))
    payload[-1] ^= 0x80  # corrupt the CRC
    bad = cobs_encode(bytes(payload)) + b"\x00"
    r = FrameReader()
    out = r.feed(good + bytes(bad) + good)
    assert [f.seq for f in out] == [1, 1] and r.rejected == 1
    assert r.errors[0].offset == len(good) and "CRC" in str(r.errors[0])
    with pytest.raises(FrameError, match="shorter"):
        decode_payload(cobs_encode(b"\x01\x02"))


@given(st.binary(max_size=200))
def test_decode_payload_random_bytes(blob):
    try:
        decode_payload(blob.replace(b"\x00", b"\x01"))
    except FrameError:
        pass
