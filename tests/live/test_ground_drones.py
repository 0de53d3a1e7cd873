"""A distinct MAVLink system per drone when a message names its drone (GroundPublisher.sysid_for),
heard by a pymavlink listener on loopback; receiver messages carrying ``drone`` go through the relay."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from _livehelpers import CB
from _bridgehelpers import MavListener
from npulse.host.ground.publish import GroundOutError, GroundPublisher
from npulse.host.ground.relay import Relay
from npulse.host.receiver import Message
from npulse.protocol.messages import Content


@dataclass
class DroneMessage(Message):
    """A receiver message that names its drone (the field Message itself gains with transmitter IDs)."""

    drone: int | None = None


def _voted(t_us, content, drone):
    return DroneMessage(t_us, t_us - 300_000, t_us - 10_000, None, (0, 1, 2, 3), None, (), content, "ok", 3, 3,
                        kind="voted", drone=drone)


def _att(axis, v):
    return Content("value1", 1, sensor="attitude", axis=axis, value=v)


def _run(messages, **kw):
    relay = Relay(CB)
    gcs = MavListener()
    try:
        pub = GroundPublisher(f"udpout:127.0.0.1:{gcs.port}", **kw)
        pub.stream_time(0)
        items = []
        for m in messages:
            items += relay.feed(m)
        items += relay.flush()
        for it in items:
            pub.publish(it)
        pub.stream_time(1_000_000)
        pub.close()
        return gcs.pump(), pub, items
    finally:
        gcs.close()


def _by_system(got, mtype):
    return {m.get_srcSystem(): m for m in got if m.get_type() == mtype}


def test_each_drone_is_its_own_system_with_its_own_attitude():
    msgs = []
    for k, (axis, a, b) in enumerate([("x", 0.1, -0.3), ("y", 0.2, -0.2), ("z", 1.5, 2.5)]):
        msgs += [_voted(1_000_000 + 10 * k, _att(axis, a), 1), _voted(1_000_005 + 10 * k, _att(axis, b), 2)]
    msgs += [_voted(1_200_000, Content("predefined", text="Low battery"), 2),
             _voted(1_300_000, Content("value1", 1, sensor="altitude", axis="x", value=7.5), None)]
    got, pub, items = _run(msgs)
    assert [i.drone for i in items] == [1, 2, 1, 2, 1, 2, 2, None]
    att = _by_system(got, "ATTITUDE")
    assert set(att) == {1, 2}  # default rule: drone d is system --sysid + d - 1
    assert (att[1].roll, att[1].pitch, att[1].yaw) == pytest.approx((0.1, 0.2, 1.5))
    assert (att[2].roll, att[2].pitch, att[2].yaw) == pytest.approx((-0.3, -0.2, 2.5))  # never mixed
    assert [m.get_srcSystem() for m in got if m.get_type() == "STATUSTEXT"] == [2]
    assert [m.get_srcSystem() for m in got if m.get_type() == "NAMED_VALUE_FLOAT" and m.name.startswith("ALT")] == [1]
    hb = [m.get_srcSystem() for m in got if m.get_type() == "HEARTBEAT"]
    assert hb.count(2) >= 2 and hb.count(1) >= 2  # drone 2 announced itself, then every second
    assert {m.get_srcComponent() for m in got} == {191}
    for s in (1, 2):  # each system numbers its own frames
        seqs = [m.get_seq() for m in got if m.get_srcSystem() == s]
        assert seqs == list(range(len(seqs)))
    assert pub.summary()["drone_sysids"] == {"1": 1, "2": 2}


def test_sysid_base_and_map_and_out_of_range():
    msgs = [_voted(1_000_000, Content("predefined", text="Low battery"), d) for d in (1, 2, 250)]
    got, pub, _ = _run(msgs, sysid=5, sysid_base=10, sysid_map={2: 42})
    assert [m.get_srcSystem() for m in got if m.get_type() == "STATUSTEXT"] == [11, 42]  # 10 + 1; the map
    assert pub.summary()["unmapped_drone"] == 1  # 10 + 250 > 255: counted, not sent under another id
    assert set(_by_system(got, "HEARTBEAT")) == {5, 11, 42}
    with pytest.raises(GroundOutError):
        GroundPublisher("udpout:127.0.0.1:9", sysid_map={1: 0})


def test_same_text_from_two_drones_is_two_items_and_mode2_pairs_within_a_drone():
    low = Content("predefined", text="Low battery")
    r = Relay(CB)
    per_led = [DroneMessage(700_000, 0, 600_000, k, (k,), None, (), low, "ok", 3, 3, drone=1 + k // 2)
               for k in range(4)]
    out = [i for m in per_led for i in r.feed(m)] + r.flush()
    assert sorted((i.text, i.drone) for i in out) == [("Low battery", 1), ("Low battery", 2)]
    r = Relay(CB)
    val = DroneMessage(900_000, 0, 800_000, 0, (0,), None, (), Content("value2", 1, axis="x", value=0.5),
                       "ok", 3, 3, drone=1)
    other = DroneMessage(900_000, 0, 800_000, 3, (3,), None, (), Content("sensor", sensor="gyroscope"),
                         "ok", 3, 3, drone=2)
    out = r.feed(other) + r.feed(val) + r.flush()
    assert [(i.name, i.drone) for i in out] == [("M2_X", 1)]  # drone 2's sensor digit is not drone 1's


def test_receive_rejects_a_bad_sysid_map(tmp_path, capsys):
    from npulse.host.cli import main

    with pytest.raises(SystemExit) as e:
        main(["receive", str(tmp_path / "none.npy"), "--codebook", "codebooks/paper-90.yaml", "--sysid-map", "1:11"])
    assert e.value.code != 0 and "DRONE=SYSID" in capsys.readouterr().err
