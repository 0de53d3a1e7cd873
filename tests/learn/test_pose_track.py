from dataclasses import dataclass, field

import numpy as np

from npulse.host.pose.camera import camera_from_dict
from npulse.host.pose.estimate import estimate, summary
from npulse.host.pose.layout import parse_layout
from npulse.host.pose.track import ObservationCollector, Observations, positions_at
from npulse.protocol.messages import Content


@dataclass
class FakeTrack:
    id: int
    history: list = field(default_factory=list)


@dataclass
class FakeMsg:
    track: int
    start_us: int
    end_us: int
    status: str
    content: Content
    kind: str = "led"
    symbols: tuple = ()
    copy_starts: tuple = ()
    copy_symbols: tuple = ()


def test_only_certified_samples_are_used():
    tr = FakeTrack(3, [(t, 100.0 + t * 1e-5, 50.0) for t in range(0, 1_000_000, 10_000)])
    col = ObservationCollector(max_message_us=300_000)
    col.see_tracks([tr])
    col.add_messages([
        FakeMsg(3, 200_000, 250_000, "ok", Content("led_id", 3, led_id=2)),
        FakeMsg(3, 400_000, 450_000, "invalid", Content("led_id", 3, led_id=2)),
        FakeMsg(3, 500_000, 900_000, "ok", Content("led_id", 3, led_id=2)),  # too long
        FakeMsg(9, 500_000, 550_000, "ok", Content("led_id", 3, led_id=1)),  # unknown track
    ])
    obs = col.result()
    assert obs.ids() == [2] and obs.messages == 1
    a = obs.by_id[2]
    assert a[:, 0].min() == 200_000 and a[:, 0].max() == 250_000 and len(a) == 6
    assert obs.skipped == {"not_ok": 1, "too_long": 1, "no_track": 1}


def test_only_the_copies_that_carry_the_id_certify_samples():
    """A message's end can reach into stray pulses after its last copy: samples are certified from
    each copy that carries the ID to 20 ms after its start, not to the message's end."""
    tr = FakeTrack(3, [(t, 100.0, 50.0) for t in range(0, 1_000_000, 5_000)])
    col = ObservationCollector()
    col.see_tracks([tr])
    col.add_messages([FakeMsg(3, 200_000, 600_000, "ok", Content("led_id", 3, led_id=2), symbols=("LED_2",),
                              copy_starts=(200_000, 234_000, 268_000),
                              copy_symbols=(("LED_2",), ("LED_2", "GPS_LOST"), ("LED_2",)))])
    t = col.result().by_id[2][:, 0]
    assert list(t) == [200_000, 205_000, 210_000, 215_000, 220_000, 270_000, 275_000, 280_000, 285_000]


def test_conflicting_positions_are_left_out():
    obs = Observations({1: np.array([[0, 10.0, 10.0], [5_000, 40.0, 10.0]]), 2: np.array([[0, 20.0, 20.0]])})
    ids, pts, conflicts = positions_at(obs, 2_000, 10_000)
    assert ids == [2] and conflicts == [1]
    np.testing.assert_allclose(pts, [[20.0, 20.0]])


def test_estimate_reports_gaps_and_summary():
    lay = parse_layout("leds:\n  1: [0.1, 0.1, 0]\n  2: [0.1, -0.1, 0]\n  3: [-0.1, -0.1, 0]\n  4: [-0.12, 0.1, 0]\n",
                       "sq.yaml")
    cam = camera_from_dict({"f_px": 1000.0, "cx": 320.0, "cy": 240.0})
    R = np.diag([1.0, -1.0, -1.0])
    t = np.array([0.0, 0.0, 5.0])
    uv = cam.project(R, t, lay.points)
    by = {i + 1: np.array([[0, *uv[i]], [10_000, *uv[i]]]) for i in range(4)}
    by[4] = by[4][:1]  # LED 4 seen only at t = 0
    by[3] = by[3][:1]
    poses = estimate(Observations(by), lay, cam, window_us=4_000)
    assert [p.status for p in poses][1] == "too-few"
    assert poses[0].good and abs(poses[0].t[2] - 5.0) < 1e-3
    s = summary(poses)
    assert s["times"] == 2 and s["good"] == 1 and s["status"]["too-few"] == 1
