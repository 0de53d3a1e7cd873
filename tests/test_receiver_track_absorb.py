"""A locked track absorbs only its own LED's cluster (closer than ``merge_px``), not every cluster in
the association gate (issue 12, uav-mode3-near-props seed 1100 at 0.2 s: a clutter track locked by a
blade's flashes 11 px from LED 1 swallowed LED 1's clusters, so its track was born two copies late)."""

from __future__ import annotations

from npulse.host.receiver.detect import Cluster
from npulse.host.receiver.track import Tracker


def _locked_clutter(tk: Tracker, t: int):
    (tr,) = tk.update([Cluster(400.0, 300.0, 20, 1.0)], t)
    tr.last_good_us = t  # a stray good pulse locked it (what a blade's flash does)
    return tr


def test_a_locked_track_does_not_swallow_a_led_beside_it():
    tk = Tracker()
    clutter = _locked_clutter(tk, 10_000)
    tracks = tk.update([Cluster(407.0, 300.0, 30, 1.0)], 15_000)  # a LED 7 px away: inside the 10 px gate
    assert tk.locked(clutter, 15_000)
    others = [t for t in tracks if t.id != clutter.id]
    assert len(others) == 1 and (others[0].x, others[0].y) == (407.0, 300.0)
    assert (clutter.x, clutter.y) == (400.0, 300.0)  # not moved by the other source's cluster


def test_a_locked_track_still_absorbs_its_own_leds_cluster():
    tk = Tracker()
    tr = _locked_clutter(tk, 10_000)
    tracks = tk.update([Cluster(401.5, 300.5, 30, 1.0)], 15_000)  # its LED, within merge_px
    assert [t.id for t in tracks] == [tr.id]
    assert (tr.x, tr.y) == (400.0, 300.0) and tr.last_seen_us == 15_000
