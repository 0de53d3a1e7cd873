"""Determinism by seed, streaming == whole, prefix consistency, time order."""

from __future__ import annotations

import json

import numpy as np
import pytest

from npulse.host.sim import iter_simulate, simulate

from _simhelpers import same_events


@pytest.fixture(scope="module")
def run_a():
    return simulate("outdoor-d4", seed=7, duration_s=0.6)


def test_same_seed_same_run(run_a):
    b = simulate("outdoor-d4", seed=7, duration_s=0.6)
    assert run_a.events.size > 1000
    assert same_events(run_a.events, b.events)
    assert json.dumps(run_a.truth, sort_keys=True) == json.dumps(b.truth, sort_keys=True)


def test_other_seed_other_run(run_a):
    c = simulate("outdoor-d4", seed=8, duration_s=0.6)
    assert not same_events(run_a.events, c.events)
    assert c.truth["seed"] == 8


def test_sorted_and_in_range(run_a):
    ev = run_a.events
    assert np.all(np.diff(ev["t"]) >= 0)
    assert ev["t"].min() >= 0 and ev["t"].max() < 600_000
    assert ev["x"].max() < 1280 and ev["y"].max() < 720
    assert set(np.unique(ev["p"]).tolist()) <= {0, 1}


def test_streaming_equals_whole(run_a):
    chunks = list(iter_simulate("outdoor-d4", seed=7, duration_s=0.6))
    assert len(chunks) > 10  # one per 10 ms slice with events
    for a, b in zip(chunks, chunks[1:]):
        assert a["t"][-1] <= b["t"][0]
    assert same_events(np.concatenate(chunks), run_a.events)


def test_longer_run_extends_shorter(run_a):
    short = simulate("outdoor-d4", seed=7, duration_s=0.3)
    head = run_a.events[run_a.events["t"] < 300_000]
    assert same_events(short.events, head)


def test_uav_deterministic():
    a = simulate("uav-mode3", seed=2, duration_s=0.12)
    b = simulate("uav-mode3", seed=2, duration_s=0.12)
    assert a.events.size > 10_000
    assert same_events(a.events, b.events)
    assert a.truth["rig"]["altitude_m"] == b.truth["rig"]["altitude_m"]
    assert 15.0 <= a.truth["rig"]["altitude_m"] <= 30.0
