"""A body's identified LEDs keep their layout (host/receiver/track.py ``Tracker._layout``, issue 12).

The tracker remembers where the last confirmed LED IDs were; when three or more tracks are born in one
step where that layout, moved as a rigid body, puts three of its LEDs, the fourth LED gets a track at
its place (its one-pulse copy is under the detector's threshold beside a blade). Locked tracks of one body
move together when two or more proven ones absorb clusters displaced alike (``Tracker._body_shift``)."""

from __future__ import annotations

import cmath

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from npulse.host.receiver.detect import Cluster
from npulse.host.receiver.track import Tracker

LAYOUT = {1: (690.8, 439.3), 2: (713.4, 400.9), 3: (700.1, 374.5), 4: (679.2, 395.5)}  # uav-mode3 2302 at 1.7 s


def _tracker() -> Tracker:
    tk = Tracker()
    tk.layout_us = 200_000
    for k, (x, y) in LAYOUT.items():
        tk.remember(k, 1_700_000, x, y)
    return tk


def _moved(k: int, shift: complex, turn_deg: float = 0.0, scale: float = 1.0) -> tuple[float, float]:
    c = np.mean([complex(*v) for v in LAYOUT.values()])
    z = (complex(*LAYOUT[k]) - c) * scale * cmath.exp(1j * np.radians(turn_deg)) + c + shift
    return z.real, z.imag


def _clusters(ids, **move) -> list[Cluster]:
    return [Cluster(*_moved(k, **move), 30, 1.0) for k in ids]


def test_the_missing_led_gets_a_track_where_the_layout_puts_it():
    tk = _tracker()
    tracks = tk.update(_clusters((2, 3, 4), shift=complex(-35.0, 19.0), turn_deg=8.0), 3_202_500)
    assert len(tracks) == 4
    x, y = _moved(1, shift=complex(-35.0, 19.0), turn_deg=8.0)
    made = [tr for tr in tracks if tr.weight == 0]
    assert len(made) == 1
    assert np.hypot(made[0].x - x, made[0].y - y) < 0.5
    assert made[0].born_us == 3_202_500 and Tracker.tentative(made[0])


def test_without_the_rule_no_track_is_made():
    tk = _tracker()
    tk.layout_us = None
    assert len(tk.update(_clusters((2, 3, 4), shift=complex(-35.0, 19.0)), 3_202_500)) == 3


def test_two_fresh_tracks_are_not_enough():
    tk = _tracker()
    assert len(tk.update(_clusters((2, 3), shift=complex(-35.0, 19.0)), 3_202_500)) == 2


def test_fresh_tracks_in_no_rigid_motion_of_the_layout_make_nothing():
    tk = _tracker()
    c = _clusters((2, 3, 4), shift=complex(-35.0, 19.0))
    c[0] = Cluster(c[0].x + 12.0, c[0].y - 9.0, 30, 1.0)  # one of them elsewhere: a blade, not the body
    assert len(tk.update(c, 3_202_500)) == 3


@pytest.mark.parametrize("turn_deg, scale", [(35.0, 1.0), (0.0, 1.6)])
def test_a_turn_or_zoom_no_body_makes_in_a_transmission_gap_makes_nothing(turn_deg, scale):
    tk = _tracker()
    assert len(tk.update(_clusters((2, 3, 4), shift=complex(5.0, 5.0), turn_deg=turn_deg, scale=scale), 3_202_500)) == 3


def test_a_stale_layout_entry_is_not_used():
    tk = _tracker()
    tk.remember(1, 100_000, *LAYOUT[1])  # LED 1 last confirmed long before the others: not one layout
    assert len(tk.update(_clusters((2, 3, 4), shift=complex(-35.0, 19.0)), 3_202_500)) == 3


def test_a_track_already_at_the_place_gets_no_twin():
    tk = _tracker()
    x, y = _moved(1, shift=complex(-35.0, 19.0))
    tk.update([], 3_000_000)
    from npulse.host.receiver.track import Track
    tk.tracks.append(Track(99, x + 1.0, y, last_good_us=2_990_000, last_seen_us=2_990_000, t_us=3_000_000))
    tracks = tk.update(_clusters((2, 3, 4), shift=complex(-35.0, 19.0)), 3_202_500)
    assert len(tracks) == 4 and not [tr for tr in tracks if tr.weight == 0 and tr.born_us == 3_202_500]


@settings(max_examples=60, deadline=None)
@given(dx=st.floats(-200, 200), dy=st.floats(-200, 200), turn=st.floats(-15, 15), scale=st.floats(0.85, 1.15),
       missing=st.sampled_from([1, 2, 3, 4]))
def test_any_rigid_motion_within_the_bounds_places_the_missing_led(dx, dy, turn, scale, missing):
    tk = _tracker()
    ids = [k for k in LAYOUT if k != missing]
    move = dict(shift=complex(dx, dy), turn_deg=turn, scale=scale)
    tracks = tk.update(_clusters(ids, **move), 3_202_500)
    made = [tr for tr in tracks if tr.weight == 0]
    x, y = _moved(missing, **move)
    assert len(made) == 1 and np.hypot(made[0].x - x, made[0].y - y) < 0.5


def test_a_layout_too_small_to_tell_its_leds_apart_is_not_used():
    tk = Tracker()
    tk.layout_us = 200_000
    small = {1: (600.0, 400.0), 2: (606.0, 400.0), 3: (606.0, 406.0), 4: (600.0, 406.0)}  # a far body: 6 px apart
    for k, (x, y) in small.items():
        tk.remember(k, 1_700_000, x, y)
    assert len(tk.update([Cluster(x + 20.0, y, 30, 1.0) for k, (x, y) in small.items() if k != 1], 3_202_500)) == 3


def _locked_body(t_us: int) -> Tracker:
    from npulse.host.receiver.track import Track

    tk = Tracker()
    for i, (x, y) in enumerate(LAYOUT.values()):
        tk.tracks.append(Track(i, x, y, last_good_us=t_us - 4000, last_seen_us=t_us - 4000, t_us=t_us - 4000,
                               proven_us=t_us - 1_000_000))
    tk.next_id = len(LAYOUT)
    return tk


def _two_moved(xs) -> list[Cluster]:
    """The clusters of the body's first two LEDs, 6.7 and 6.4 px off their locked tracks (one motion)."""
    return [Cluster(xs[0][0] + 6.7, xs[0][1], 60, 1.0), Cluster(xs[1][0] + 6.4, xs[1][1] - 1.3, 60, 1.0)]


def _assert_moved_by_the_median(tracks, xs) -> None:
    """All four tracks moved by the median of ``_two_moved``'s displacements, (6.55, -0.65) px."""
    for tr, (x, y) in zip(sorted(tracks, key=lambda tr: tr.id), xs):
        assert abs(tr.x - (x + 6.55)) < 0.1 and abs(tr.y - (y - 0.65)) < 0.1


def test_a_body_whose_leds_moved_in_a_copy_gap_moves_its_locked_tracks_together():
    """uav-mode3 2311 at 6.24 s: the LEDs moved 6 px in a copy gap; two of them pulse again (their
    clusters 6.5 px from the locked tracks), the other two are still dark: all four move."""
    t = 6_237_500
    tk = _locked_body(t)
    xs = list(LAYOUT.values())
    clusters = _two_moved(xs)
    tracks = tk.update(clusters, t)
    assert len(tracks) == 4
    _assert_moved_by_the_median(tracks, xs)


def test_clusters_displaced_differently_move_no_locked_track():
    t = 6_237_500
    tk = _locked_body(t)
    xs = list(LAYOUT.values())
    clusters = [Cluster(xs[0][0] + 6.7, xs[0][1], 60, 1.0), Cluster(xs[1][0] + 1.0, xs[1][1] + 5.0, 60, 1.0)]
    tracks = tk.update(clusters, t)
    assert [(tr.x, tr.y) for tr in sorted(tracks, key=lambda tr: tr.id)] == xs


@pytest.mark.parametrize("dark_absorb_us", [None, 33_800])  # 33.8 ms: the receiver's copy-gap window at paper-90
def test_tracks_that_never_carried_an_ok_message_are_not_evidence_of_the_body(dark_absorb_us):
    """Not even inside a transmission (``dark_absorb_us`` set): near the blades clutter tracks locked by
    stray good pulses are inside a transmission too (measured: as evidence they cost 4 IDs on held-out
    uav-mode3-near-props seeds 1000-1006)."""
    t = 6_237_500
    tk = _locked_body(t)
    tk.dark_absorb_us = dark_absorb_us
    for tr in tk.tracks:
        tr.proven_us = None
    xs = list(LAYOUT.values())
    clusters = _two_moved(xs)
    assert [(tr.x, tr.y) for tr in sorted(tk.update(clusters, t), key=lambda tr: tr.id)] == xs


def test_without_body_shift_locked_tracks_stay():
    t = 6_237_500
    tk = _locked_body(t)
    tk.body_shift = False
    xs = list(LAYOUT.values())
    clusters = _two_moved(xs)
    assert [(tr.x, tr.y) for tr in sorted(tk.update(clusters, t), key=lambda tr: tr.id)] == xs


def test_the_missing_leds_own_track_moves_to_its_place_instead_of_a_twin():
    """uav-mode3 2308 at 4.70 s: LED 1's track (its ID decoded) was dragged 9 px off by blade bursts."""
    from npulse.host.receiver.track import Track

    tk = _tracker()
    x, y = _moved(1, shift=complex(-35.0, 19.0))
    tk.tracks.append(Track(7, x - 9.0, y - 2.0, last_good_us=1_750_000, last_seen_us=3_190_000, t_us=3_190_000,
                           led_id=1, proven_us=1_800_000))
    tk.next_id = 8
    tracks = tk.update(_clusters((2, 3, 4), shift=complex(-35.0, 19.0)), 3_202_500)
    own = [tr for tr in tracks if tr.id == 7]
    assert len(tracks) == 4 and len(own) == 1
    assert np.hypot(own[0].x - x, own[0].y - y) < 0.5 and own[0].reacquired_us == 3_202_500


def test_a_window_centroid_that_lags_a_moving_body_is_no_shift():
    """uav-yaw360-mode3 1650000 (dense): the LEDs move ~300 px/s; a 20 ms window's cluster lies where
    they were ~7 ms earlier (2-3 px behind), while the locked tracks' predictions are right. Compared
    with the prediction at the cluster's own time (its events' mean time) there is no displacement,
    and the tracks stay on their predictions; the same clusters timed at the step did shift them."""
    t = 6_237_500
    v = (0.3, -0.1)  # px per µs x 1e3: 300 px/s, -100 px/s
    for timed in (True, False):
        tk = _locked_body(t)
        for tr in tk.tracks:
            tr.vx, tr.vy = v[0] / 1e3, v[1] / 1e3
        xs = [tr.predict(t) for tr in tk.tracks]
        t_c = t - 7_500
        clusters = [Cluster(x - 7.5 * v[0], y - 7.5 * v[1], 60, 1.0, t_c if timed else None) for x, y in xs[:2]]
        moved = [np.hypot(*np.subtract(tr.predict(t), xy)) for tr, xy in zip(sorted(tk.update(clusters, t), key=lambda tr: tr.id), xs)]
        if timed:
            assert max(moved) < 1e-6
        else:
            assert min(moved) > 2.0


def test_a_timed_cluster_displaced_from_the_prediction_at_its_time_still_shifts_the_body():
    t = 6_237_500
    tk = _locked_body(t)
    xs = list(LAYOUT.values())
    clusters = [Cluster(c.x, c.y, c.weight, c.radius, t - 7_500) for c in _two_moved(xs)]
    tracks = tk.update(clusters, t)
    _assert_moved_by_the_median(tracks, xs)  # the tracks have no velocity
