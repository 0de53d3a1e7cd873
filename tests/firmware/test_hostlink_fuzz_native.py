"""SET_TIMING through the firmware's own host-link parser, natively (build/firmware-native/hostlink_replay:
src/hostlink.cpp + src/app.cpp + src/timeline.cpp under ASan/UBSan), against the rule in
npulse.protocol.hostlink (firmware_timing_problem) and SPEC.md Sect. 6, with hypothesis (issue 14:
1 µs resolution, edge grid gcd(t_on, t_off) >= 50 µs, 16-bit countdowns; bad values answered
ACK result=2, never a crash)."""

from __future__ import annotations

import math
import shutil
import subprocess

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import fwsim
from fwsim import ROOT

from npulse.protocol.codebook import load_codebook
from npulse.protocol.hostlink import Cmd, FrameReader, Result, encode_frame, firmware_timing_problem

pytestmark = pytest.mark.skipif(shutil.which("g++") is None or shutil.which("make") is None,
                                reason="g++ or make not found")
REPLAY = ROOT / "build" / "firmware-native" / "hostlink_replay"
FW_CB = load_codebook(ROOT / "codebooks" / "paper-90.yaml")  # the firmware's table (Makefile FIRMWARE_CODEBOOK)
FRAME_PERIODS = FW_CB.frame_periods


@pytest.fixture(scope="module", autouse=True)
def built():
    fwsim.make("firmware-hostlink-replay")


def expected(tp: int, on: int, b: int, g: int, gt: int, r: int, online: int) -> Result:
    """The firmware's answer by the documented rules (SPEC.md Sect. 6 and src/timeline.h)."""
    if on == 0 or on >= tp or b < 1 or g <= b or gt <= g or r < 1 or online < 1:
        return Result.BAD_VALUE
    if b * tp > 10_000_000 or g * tp > 10_000_000 or gt * tp > 100_000_000:  # 32-bit headroom bounds
        return Result.BAD_VALUE
    if firmware_timing_problem(tp, on, b, g, FRAME_PERIODS) is not None:
        return Result.BAD_VALUE
    return Result.OK


def replay(frames: bytes) -> list[tuple[int, int]]:
    r = subprocess.run([str(REPLAY)], input=frames, capture_output=True, timeout=60)
    assert r.returncode == 0, r.stderr.decode(errors="replace")
    got = FrameReader().feed(r.stdout)
    return [(f.seq, f.body["result"]) for f in got if f.type == Cmd.ACK]


GRIDS = [1, 5, 10, 40, 49, 50, 51, 80, 99, 100, 101, 125, 150, 1000, 30000]
u8, u16 = st.integers(0, 255), st.integers(0, 65535)
# structured: t_on, t_off as multiples of a grid near the 50 µs limit; plus raw random fields
structured = st.builds(lambda grid, a, c, b, g, gt, r, on_ms: (grid * (a + c), grid * a, b, g, gt, r, on_ms),
                       st.sampled_from(GRIDS), st.integers(1, 400), st.integers(1, 400),
                       st.integers(1, 20), st.integers(1, 255), st.integers(1, 255), st.integers(0, 5),
                       st.integers(0, 5000))
raw = st.tuples(u16, u16, u8, u8, u8, u8, u16)
bodies = st.lists(st.one_of(structured, raw), min_size=1, max_size=60)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(bodies)
def test_set_timing_matches_the_documented_rule(cases):
    cases = [c for c in cases if c[0] <= 65535 and c[1] <= 65535]
    assume(cases)
    stream = b"".join(encode_frame(Cmd.SET_TIMING, i & 0xFF, pulse_period_us=tp, pulse_on_us=on,
                                   symbol_off_periods=b, message_gap_periods=g, transmission_gap_periods=gt,
                                   redundancy=r, online_period_ms=om)
                      for i, (tp, on, b, g, gt, r, om) in enumerate(cases))
    acks = replay(stream)
    assert len(acks) == len(cases), (len(acks), len(cases))
    for i, (c, (seq, res)) in enumerate(zip(cases, acks)):
        assert seq == i & 0xFF
        assert res == expected(*c), f"SET_TIMING {c}: firmware {Result(res).name}, rule {expected(*c).name}"


def test_fast_codebooks_and_the_limit():
    """The rule on the shipped fast codebooks: t_p 250 µs (125 µs halves: finer than 10 µs) is accepted,
    t_p 100 µs (50 µs grid, the limit since issue 14's ring of port writes) too, t_p 80 µs (40 µs) is
    not, and the firmware says the same."""
    probes = {"tp250": (250, 125), "tp200": (200, 100), "tp100": (100, 50), "tp160": (160, 80),
              "tp80": (80, 40), "on1020": (2000, 1020), "tp2300": (2300, 1150), "tp2005": (2005, 1000)}
    want = {"tp250": Result.OK, "tp200": Result.OK, "tp100": Result.OK, "tp160": Result.OK,
            "tp80": Result.BAD_VALUE, "on1020": Result.BAD_VALUE, "tp2300": Result.OK, "tp2005": Result.BAD_VALUE}
    stream = b"".join(encode_frame(Cmd.SET_TIMING, i, pulse_period_us=tp, pulse_on_us=on, symbol_off_periods=5,
                                   message_gap_periods=15, transmission_gap_periods=50, redundancy=3,
                                   online_period_ms=3000) for i, (tp, on) in enumerate(probes.values()))
    acks = replay(stream)
    assert [Result(r) for _, r in acks] == list(want.values()), acks
    # the 16-bit countdown: t_p 39 ms with a 100 µs grid, G = 254 t_p (99,060 grids) is refused,
    # G = 15 t_p (with the 90-t_p fixed frame: 40,950 grids) is accepted
    far = [(254, 255, Result.BAD_VALUE), (15, 50, Result.OK)]
    acks = replay(b"".join(encode_frame(Cmd.SET_TIMING, i, pulse_period_us=39000, pulse_on_us=100,
                                        symbol_off_periods=5, message_gap_periods=g, transmission_gap_periods=gt,
                                        redundancy=3, online_period_ms=3000) for i, (g, gt, _) in enumerate(far)))
    assert [Result(r) for _, r in acks] == [w for _, _, w in far], acks
    assert "16-bit" in firmware_timing_problem(39000, 100, 5, 254, FRAME_PERIODS)
    assert firmware_timing_problem(100, 50) is None  # a 50 µs grid: the limit (issue 14)
    assert "grid" in firmware_timing_problem(80, 40) and "40 us" in firmware_timing_problem(80, 40)
    assert math.gcd(125, 125) >= 100 and firmware_timing_problem(250, 125) is None
