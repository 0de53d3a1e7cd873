"""Time follows events: the receiver jumps over idle stretches (``Receiver._skip_idle``) and gives
the messages it gives when it runs every 5 ms step of the grid."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.protocol import messages
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from receiver_synth import render

CB = Paper90Codec.codebook()
POS = [(400, 300), (480, 300), (400, 380), (470, 390)]


class EveryStep(Receiver):
    SKIP_IDLE = False


def _scene():
    trs = [messages.mode1_value(CB, "gyroscope", "x", 0.258), messages.mode3_ids(CB),
           messages.offline(CB, ["Low battery"])]
    return render(build_timeline(CB, trs).edges, POS, seed=4)


SCENE = _scene()


def _run(cls, ev, chunks=(), cfg=None):
    rx = cls(CB, cfg or ReceiverConfig())
    out = []
    for part in np.split(ev, list(chunks)):
        out += rx.feed(part)
    return out + rx.flush(), rx


def _full(msgs):
    return [m.to_dict() for m in msgs]


def _with_gaps(ev, gaps):
    """``ev`` with every event after each cut time moved later by its gap (silence in between)."""
    out = ev.copy()
    t = ev["t"].copy()
    for cut, gap in gaps:
        t = np.where(ev["t"] >= cut, t + gap, t)
    out["t"] = t
    return out


@settings(max_examples=12, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 1_500_000), st.integers(1, 3_000_000)), min_size=1, max_size=4),
       st.lists(st.integers(1, 60_000), max_size=4, unique=True))
def test_skipping_idle_steps_changes_nothing(gaps, cuts):
    """Silences of any length at any place, fed in any chunks: jumping == running every step
    (messages, with their emission times, and stats)."""
    ev = _with_gaps(SCENE, gaps)
    cuts = sorted(c for c in cuts if c < ev.size)
    ref, rx_ref = _run(EveryStep, ev)
    got, rx = _run(Receiver, ev, cuts)
    assert _full(got) == _full(ref)
    st_ref, st_got = dict(rx_ref.stats), dict(rx.stats)
    assert st_got.pop("steps_run") <= st_ref.pop("steps_run")
    assert st_got == st_ref


def _far(t_far):
    lone = np.zeros(1, dtype=EVENT_DTYPE)
    lone["x"], lone["y"], lone["t"], lone["p"] = 10, 10, t_far, 1
    return np.concatenate([SCENE, lone])


def _content(msgs):
    return sorted((m.kind, m.track, m.status, m.symbols, m.start_us, m.end_us, m.copies, m.agree) for m in msgs)


def test_event_an_hour_later_costs_a_few_steps():
    """One event an hour after the others: 720,000 grid steps more, of which only those at the
    timeouts' deadlines run; the messages are those of the file without it (every step would
    take minutes)."""
    base, rx0 = _run(Receiver, SCENE)
    hour = int(SCENE["t"][-1]) + 3_600_000_000
    msgs, rx = _run(Receiver, _far(hour))
    assert _content(msgs) == _content(base)
    assert rx.stats["steps"] == hour // 5_000 - int(SCENE["t"][0]) // 5_000 + 1  # the last one at flush
    assert rx.stats["steps_run"] <= rx0.stats["steps_run"] + 20


def test_event_at_2_pow_40_us():
    msgs, rx = _run(Receiver, _far(2**40))
    base, rx0 = _run(Receiver, SCENE)
    assert _content(msgs) == _content(base)
    assert rx.stats["steps_run"] <= rx0.stats["steps_run"] + 20
    assert rx.stats["steps"] > 2**40 // 5_000 - 1_000


def test_far_event_then_more_events_decode():
    """After a long silence the receiver decodes again (state flushed by the timeouts, not stuck)."""
    later = SCENE.copy()
    later["t"] += 3_600_000_000
    ev = np.concatenate([SCENE, later])
    msgs, rx = _run(Receiver, ev)
    base, _ = _run(Receiver, SCENE)
    ok = [m for m in msgs if m.status == "ok"]
    assert len(ok) == 2 * len([m for m in base if m.status == "ok"])
    assert rx.stats["steps_run"] < 3 * rx.stats["steps_run"] // 2 + 2 * len(SCENE)  # sanity


def test_decode_cli_file_with_an_event_an_hour_later(tmp_path):
    """``npulse decode`` on a real file: one event an hour after the others adds a few steps run."""
    import json

    from npulse.host.events.npyfmt import write_npy
    from test_cli import npulse

    hour = int(SCENE["t"][-1]) + 3_600_000_000
    summaries = []
    for name, ev in (("base.npy", SCENE), ("far.npy", _far(hour))):
        write_npy(tmp_path / name, ev)
        out = npulse("decode", str(tmp_path / name), "--codebook", "codebooks/paper-90.yaml", "--json").stdout
        lines = [json.loads(x) for x in out.splitlines()]
        summaries.append((lines[-1], sorted((m["symbols"], m["status"], m["start_us"]) for m in lines[:-1])))
    (base, msgs0), (far, msgs1) = summaries
    assert msgs1 == msgs0
    assert far["stats"]["steps"] > 720_000 and far["stats"]["steps_run"] <= base["stats"]["steps_run"] + 20
