"""Per-body voting (host/receiver/bodies.py, VoteStage; issue 13): the mode-1 vote across LEDs never
mixes bodies. Synthetic per-LED messages of several bodies (tracks, positions, copy starts, drone IDs)
go through the receiver's vote stage; every voted record must hold the tracks of one body only.
"""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from npulse.host.receiver.bodies import BodyConfig, compatible, group_bodies
from npulse.host.receiver.message import Message
from npulse.host.receiver.vote import VoteStage
from npulse.protocol.decoder import DecodedMessage
from npulse.protocol.generated import CODECS
from npulse.protocol.messages import interpret

DRONES = CODECS["paper-90-drones"].codebook()
PAPER = CODECS["paper-90"].codebook()
CFG = BodyConfig()
COPY_US = 250_000  # a mode-1 copy and its gap, roughly
SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def message(cb, track, body_drone, start, symbols, pos, copies=3):
    starts = tuple(start + c * COPY_US for c in range(copies))
    d = DecodedMessage((track,), start, starts[-1] + 200_000, symbols, interpret(cb, symbols), "ok", copies, copies,
                       drone=body_drone)
    return Message(starts[-1] + 230_000, d.start_us, d.end_us, track, (track,), None, symbols, d.content, "ok",
                   copies, copies, tuple(symbols for _ in starts), starts, pos, "led", None, starts[-1], d,
                   drone=body_drone)


value = st.tuples(st.sampled_from("123456"), st.sampled_from("123"), st.sampled_from("1234"),
                  *[st.sampled_from("0123456789")] * 4).map(tuple)
offline = st.sampled_from([("LOW_BATTERY",), ("LANDING",)])


@st.composite
def bodies(draw, with_ids: bool):
    """(messages, body of each track): 2-3 bodies, 1-4 tracks each, simultaneous or not, the same
    content or not; with IDs anywhere in the image, without IDs farther apart than body_px."""
    n = draw(st.integers(2, 3))
    ids = draw(st.permutations([1, 2, 3, 4]))[:n] if with_ids else [None] * n
    same_content = draw(st.booleans())
    shared = draw(st.one_of(value, offline))
    t_shared = draw(st.integers(0, 2_000_000))
    msgs, body_of = [], {}
    track = 0
    for b in range(n):
        cx = draw(st.floats(0, 1200)) if with_ids else 50.0 + b * (CFG.body_px + 150.0)
        cy = draw(st.floats(0, 700))
        start = t_shared + draw(st.integers(-3000, 3000)) if draw(st.booleans()) else draw(st.integers(0, 2_000_000))
        symbols = shared if same_content else draw(st.one_of(value, offline))
        for _ in range(draw(st.integers(1, 4))):
            pos = (cx + draw(st.floats(-40, 40)), cy + draw(st.floats(-40, 40)))
            jitter = draw(st.integers(-400, 400))  # detection jitter of one LED's copy starts
            msgs.append(message(DRONES if with_ids else PAPER, track, ids[b], start + jitter, symbols, pos))
            body_of[track] = b
            track += 1
    return msgs, body_of, ids


def voted(cb, msgs):
    stage = VoteStage(cb, hold_us=30_000)
    for m in msgs:
        stage.offer(m)
    return stage.run(10**9, final=True)


@SETTINGS
@given(bodies(with_ids=True))
def test_per_body_voting_never_mixes_bodies_with_drone_ids(case):
    msgs, body_of, ids = case
    for v in voted(DRONES, msgs):
        owners = {body_of[t] for t in v.tracks}
        assert len(owners) == 1, (v.tracks, owners)
        assert v.drone == ids[owners.pop()]


@SETTINGS
@given(bodies(with_ids=False))
def test_per_body_voting_never_mixes_bodies_apart_in_the_image(case):
    """Without transmitter IDs the layout separates bodies farther apart than ``body_px``."""
    msgs, body_of, _ = case
    for v in voted(PAPER, msgs):
        assert len({body_of[t] for t in v.tracks}) == 1, v.tracks
        assert v.drone is None


def test_two_simultaneous_drones_are_two_records():
    """Issue 13: two drones 1.5 m apart sending at the same time gave one record of 7 tracks; per body
    there are two, each with its own drone and value."""
    a = ("1", "1", "4", "2", "5", "8", "1")
    b = ("2", "3", "1", "9", "8", "1", "2")
    msgs = [message(DRONES, t, 2, 100_000 + 50 * t, a, (300 + 20 * t, 300)) for t in range(4)]
    msgs += [message(DRONES, 4 + t, 3, 100_000 + 50 * t, b, (420 + 20 * t, 300)) for t in range(3)]
    out = voted(DRONES, msgs)
    assert sorted((v.drone, v.tracks, v.symbols) for v in out) == [(2, (0, 1, 2, 3), a), (3, (4, 5, 6), b)]
    # the same without IDs: copies 1.2 ms or more out of step are not one body's
    msgs = [message(PAPER, t, None, 100_000 + 50 * t, a, (300 + 20 * t, 300)) for t in range(4)]
    msgs += [message(PAPER, 4 + t, None, 140_000 + 50 * t, b, (420 + 20 * t, 300)) for t in range(3)]
    assert sorted(v.tracks for v in voted(PAPER, msgs)) == [(0, 1, 2, 3), (4, 5, 6)]


def test_compatibility_rules():
    a = message(DRONES, 0, 1, 0, ("LOW_BATTERY",), (100.0, 100.0))
    assert compatible(a, message(DRONES, 1, 1, 500, ("LOW_BATTERY",), (150.0, 100.0)), CFG)
    assert not compatible(a, message(DRONES, 1, 2, 500, ("LOW_BATTERY",), (150.0, 100.0)), CFG)  # ID
    assert not compatible(a, message(DRONES, 1, 1, 500, ("LOW_BATTERY",), (100.0 + CFG.body_px + 1, 100.0)), CFG)
    assert not compatible(a, message(DRONES, 1, 1, CFG.sync_us + 1, ("LOW_BATTERY",), (150.0, 100.0)), CFG)
    moving = lambda tid, t0, t1: (0.0, 0.0) if tid == 0 else (CFG.motion_px + 1, 0.0)  # noqa: E731
    assert not compatible(a, message(DRONES, 1, 1, 500, ("LOW_BATTERY",), (150.0, 100.0)), CFG, moving)
    # complete linkage: a third message compatible with one of two incompatible ones joins only that one
    b = message(DRONES, 1, 2, 0, ("LOW_BATTERY",), (120.0, 100.0))
    c = message(DRONES, 2, None, 0, ("LOW_BATTERY",), (110.0, 100.0))
    groups = group_bodies([a, b, c], CFG)
    assert all(len({m.drone for m in g} - {None}) <= 1 for g in groups)
