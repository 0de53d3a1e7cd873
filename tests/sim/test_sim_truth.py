"""Ground truth: consistent with the protocol timeline, and the events agree with it."""

from __future__ import annotations

import numpy as np
import pytest

from npulse.protocol.generated import Paper90Codec
from npulse.protocol.messages import Transmission
from npulse.protocol.timeline import build_timeline

from _simhelpers import led_region, near_led, run_world


@pytest.fixture(scope="module")
def uav2():
    return run_world("uav-mode2", 5, 1.2)


@pytest.fixture(scope="module")
def panel():
    return run_world("outdoor-d6", 1, 2.0)


def test_truth_schema(uav2):
    _, _, _, tr = uav2
    for key in ("npulse_sim_truth", "scenario", "seed", "duration_us", "camera", "psf", "sensor",
                "lighting", "scenario_params", "codebook", "scheme", "transmissions", "led_edges_us",
                "leds", "rig", "propellers", "samples", "event_counts"):
        assert key in tr, key
    cam = tr["camera"]
    assert (cam["width"], cam["height"]) == (1280, 720)
    assert cam["f_px"] == pytest.approx(16 / 4.86e-3)
    s = tr["samples"]
    n = len(s["t_us"])
    assert n == 1_200_000 // s["dt_us"] + 1
    assert np.asarray(s["led_px"]).shape == (n, 4, 2)
    assert np.asarray(s["R_body_to_camera"]).shape == (n, 3, 3)
    assert all(15 <= p[2] <= 31 for p in s["position_m"])
    assert len(tr["propellers"]["rps"]) == 6
    assert all(80 <= r <= 120 for r in tr["propellers"]["rps"])
    assert tr["codebook"]["fingerprint"] == Paper90Codec.codebook().fingerprint


def test_truth_rebuilds_timeline(uav2):
    """The transmissions in the truth rebuild exactly the LED edges (protocol timeline)."""
    _, _, _, tr = uav2
    cb = Paper90Codec.codebook()
    trs = [Transmission(tuple(tuple(m) for m in t["per_led"]), t["requested_start_us"], t["mode"], t["label"])
           for t in tr["transmissions"]]
    assert trs and all(t.mode == 2 for t in trs)
    tl = build_timeline(cb, trs, tr["scheme"])
    assert [e.tolist() for e in tl.edges] == tr["led_edges_us"]
    copies = [c for t in tr["transmissions"] for c in t["copies"]]
    assert len(copies) == len(tl.copies)
    for c, r in zip(copies, tl.copies):
        assert (c["led"], c["copy"], c["start_us"], c["end_us"]) == (r.led, r.copy, r.start_us, r.end_us)
    # online reading at 0.2 s (R = 3 copies per LED)
    assert tr["transmissions"][0]["start_us"] == 200_000
    assert len(tr["transmissions"][0]["copies"]) == 3 * 4


def _check_edges_seen(world, ev, tr, radius, min_frac):
    """Most rising edges are followed by ON events near that LED within 1 ms; falling by OFF."""
    ev = led_region(ev, tr)
    led, dist = near_led(ev, tr, radius)
    close = dist <= radius
    for k, e in enumerate(world.edges):
        if not e.size:
            continue
        for pol, edges in ((1, e[0::2]), (0, e[1::2])):
            t = ev["t"][close & (led == k) & (ev["p"] == pol)]
            i = np.searchsorted(t, edges, "left")
            first = np.where(i < t.size, t[np.minimum(i, t.size - 1)], np.iinfo(np.int64).max)
            lag = first - edges
            seen = lag < 1000
            assert seen.mean() >= min_frac, (k, pol, seen.mean())
            assert np.median(lag[seen]) < 300  # latency: tens to a few hundred µs


def test_uav_events_follow_timeline(uav2):
    w, ev, _, tr = uav2
    _check_edges_seen(w, ev, tr, radius=3.0, min_frac=0.95)


def test_panel_events_follow_timeline(panel):
    w, ev, _, tr = panel
    _check_edges_seen(w, ev, tr, radius=3.0, min_frac=0.98)


def test_led_events_sit_on_the_leds(uav2, panel):
    for w, ev, src, tr in (uav2, panel):
        led_ev = ev[src == 0]
        assert led_ev.size > 1000
        _, d = near_led(led_ev, tr, 0)
        assert np.median(d) < 2.5 and np.percentile(d, 99) < 6


def test_dark_leds_are_quiet(panel):
    """No LED events while every LED has been dark for > 5 ms (after the pixels settle)."""
    w, ev, src, tr = panel
    led_t = ev["t"][src == 0]
    all_edges = np.sort(np.concatenate(w.edges))
    j = np.searchsorted(all_edges, led_t, "right") - 1
    last = np.where(j >= 0, all_edges[np.maximum(j, 0)], -10**9)
    on = np.zeros(led_t.size, bool)
    for e in w.edges:
        on |= (np.searchsorted(e, led_t, "right") % 2) == 1
    quiet = (~on) & (led_t - last > 5000)
    assert quiet.sum() <= 0.002 * led_t.size


def test_leds_separable(uav2, panel):
    for _, _, _, tr in (uav2, panel):
        px = np.asarray(tr["samples"]["led_px"], float)
        d = np.sqrt(((px[:, :, None, :] - px[:, None, :, :]) ** 2).sum(-1))
        d[:, np.arange(4), np.arange(4)] = np.inf
        assert d.min() > 15  # px, far more than the blob size
        assert np.all(np.asarray(tr["samples"]["led_in_image"]) == 1)
