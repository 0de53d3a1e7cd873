"""The ``uav-two-drones`` scenario (host/sim/fleet.py; issue 13): two bodies 1.5-10 m apart, each with
its own LEDs, transmitter ID and schedule, and truth per drone that the protocol decoder confirms."""

from __future__ import annotations

import numpy as np
import pytest

from npulse.host.sim.engine import World
from npulse.protocol.decoder import decode_edges
from npulse.protocol.generated import CODECS

CB = CODECS["paper-90-drones"].codebook()


@pytest.fixture(scope="module", params=[11])
def world(request):
    w = World("uav-two-drones", request.param, 4.0, codebook=CB)
    return w, w.truth()


def test_two_bodies_with_their_own_ids_and_leds(world):
    w, tr = world
    d = tr["drones"]
    assert w.P == 8 and tr["leds"]["count"] == 8 and len(tr["led_edges_us"]) == 8
    assert len(d["ids"]) == 2 and len(set(d["ids"])) == 2 and all(1 <= i <= 4 for i in d["ids"])
    assert 1.5 <= d["separation_m"] <= 10.0
    assert [b["leds"] for b in d["bodies"]] == [[0, 1, 2, 3], [4, 5, 6, 7]]
    # both bodies in the image all the time, and as far apart as drawn (body centres, metres)
    s = tr["samples"]
    assert np.asarray(s["led_in_image"]).min() == 1
    c0 = np.asarray(d["bodies"][0]["motion"]["center0_m"])
    c1 = np.asarray(d["bodies"][1]["motion"]["center0_m"])
    assert np.hypot(*(c0 - c1)[:2]) == pytest.approx(d["separation_m"], abs=1e-4)


def test_truth_per_drone_matches_what_the_leds_send(world):
    w, tr = world
    ids = tr["drones"]["ids"]
    by_body = {0: [], 1: []}
    for t in tr["transmissions"]:
        assert t["drone"] == ids[t["body"]] and t["mode"] == 1
        assert {c["led"] // 4 for c in t["copies"]} == {t["body"]}
        by_body[t["body"]].append(t)
    assert by_body[0] and by_body[1]
    # independent schedules: the second drone starts at its own offset, with its own readings
    assert by_body[0][0]["start_us"] != by_body[1][0]["start_us"]
    assert by_body[0][0]["per_led"] != by_body[1][0]["per_led"]
    # the reference decoder reads every LED's edges as its own drone's messages
    res = decode_edges(CB, [np.asarray(e) for e in tr["led_edges_us"]], end_us=tr["duration_us"])
    for m in res.messages:
        if m.status == "ok":
            assert m.drone == ids[m.leds[0] // 4]
    sent = {(c["led"], c["start_us"]): tuple(c["symbols"]) for t in tr["transmissions"] if t["complete"]
            for c in t["copies"]}
    got = {(c.led, c.start_us): c.symbols for c in res.copies if c.status == "ok"}
    assert sent and all(got.get(k) == v for k, v in sent.items())


def test_same_seed_same_world_and_paper90_has_no_ids():
    a = World("uav-two-drones", 11, 1.0, codebook=CB).truth()
    b = World("uav-two-drones", 11, 1.0, codebook=CB).truth()
    assert a["drones"] == b["drones"] and a["led_edges_us"] == b["led_edges_us"]
    p = World("uav-two-drones", 11, 1.0).truth()  # paper-90: no transmitter IDs, bodies still two
    assert p["drones"]["ids"] == [None, None] and len(p["led_edges_us"]) == 8
