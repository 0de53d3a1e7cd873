"""Authentication end to end (issue 13 item 4, "0 spoofed or replayed messages accepted"): the
simulated camera (lab panel, lights off, seed 1301) sees four LEDs at once — the keyed transmitter
(LED 1), an unkeyed spoofer signing with another key (LED 2), a spoofer that copies the genuine
counter and tag onto other content (LED 4), and a replay of the genuine recording on LED 3 after the
original was received. The receiver (events -> tracks -> copies, key from the key file) accepts only
the genuine message; the spoofs are ``unauthenticated``, the replay ``replayed``, and both are counted
in its stats. The same through ``npulse decode --key-file``: its errors name the file and line."""

from __future__ import annotations

import json
from pathlib import Path
import numpy as np
import pytest

from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.host.sim.engine import simulate
from npulse.protocol import auth, check, timeline
from npulse.protocol.codebook import load_codebook
from npulse.protocol.messages import Transmission


ROOT = Path(__file__).resolve().parents[1]
CB = load_codebook(ROOT / "codebooks" / "paper-90-auth.yaml")
KEY = bytes.fromhex("11" * 32)
P = CB.link.leds
SEED = 1301


def _on(led, names, start):
    return Transmission(tuple(tuple(names) if k == led else () for k in range(P)), start_us=start)


def scene_edges() -> tuple[list[np.ndarray], dict]:
    gen, _ = auth.sign_transmissions(CB, [_on(0, ["LANDING"], 50_000)], KEY, 0)
    tl_gen = timeline.build_timeline(CB, gen)
    # spoofer 1: no key (signs with another one), its own counter
    forged, _ = auth.sign_transmissions(CB, [_on(1, ["EMERGENCY_LANDING"], 100_000)], bytes(32), 1)
    # spoofer 2: the genuine counter and tag symbols, other content (the check symbol recomputed)
    names = list(gen[0].per_led[0])
    names[0] = "MOTOR_FAILURE"
    spliced = [_on(3, names, 150_000)]
    # the recording of the genuine transmission, played again once the original was received
    replay = [Transmission(tuple(gen[0].per_led[0] if k == 2 else () for k in range(P)), start_us=tl_gen.end_us)]
    edges = [tl_gen.edges[0], timeline.build_timeline(CB, forged).edges[1],
             timeline.build_timeline(CB, replay).edges[2], timeline.build_timeline(CB, spliced).edges[3]]
    return edges, {"genuine": 1, "spoofed": 2, "replayed": 1}


@pytest.fixture(scope="module")
def events():
    edges, _ = scene_edges()
    end = max(int(e[-1]) for e in edges)
    return edges, simulate("indoor-dark", seed=SEED, duration_s=(end + 100_000) / 1e6, edges=edges, codebook=CB).events


def test_spoofers_and_replay_never_accepted(events):
    _, ev = events
    rx = Receiver(CB, ReceiverConfig(leds=P), key=KEY)
    msgs = rx.feed(ev) + rx.flush()
    ok = [m for m in msgs if m.status == "ok"]
    assert len(ok) == 1 and ok[0].content.text == "Landing", [(m.text, m.status, m.reason) for m in msgs]
    spoofed_ok = [m for m in ok if m.content.text != "Landing"]
    replayed_ok = [m for m in ok if m.start_us > 1_000_000]
    assert spoofed_ok == [] and replayed_ok == []
    by_status = {}
    for m in msgs:
        by_status.setdefault(m.status, []).append(m.content.text)
    assert sorted(by_status["unauthenticated"]) == ["Emergency landing", "Motor failure"], by_status
    assert by_status["replayed"] == ["Landing"]
    assert rx.stats["unauthenticated"] == 2 and rx.stats["replayed"] == 1


def test_without_the_key_nothing_is_ok(events):
    _, ev = events
    rx = Receiver(CB, ReceiverConfig(leds=P))
    msgs = rx.feed(ev) + rx.flush()
    assert msgs and not [m for m in msgs if m.status == "ok"]
    assert rx.stats["unauthenticated"] == len(msgs)


def test_the_scene_is_what_it_claims():
    edges, _ = scene_edges()
    from npulse.protocol.decoder import decode_edges

    r = decode_edges(CB, edges, auth=auth.Verifier(KEY))
    assert [(m.leds, m.status) for m in r.messages] == [((0,), "ok"), ((1,), "unauthenticated"),
                                                         ((3,), "unauthenticated"), ((2,), "replayed")]
    assert all(check.verify(list(c.counts), CB.link.check_modulus) is None for c in r.copies)  # well-formed frames


def test_decode_cli_key_file(tmp_path, events, capsys):
    from npulse.host.cli import main
    from npulse.host.events.open import write_events

    _, ev = events
    raw = tmp_path / "scene.npy"
    write_events(raw, ev)
    key = tmp_path / "key.hex"
    key.write_text("# the transmitter's key\n" + KEY.hex() + "\n")
    assert main(["decode", str(raw), "--codebook", "paper-90-auth", "--key-file", str(key), "--json", "--all"]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    status = sorted(d["status"] for d in lines if not d.get("summary"))
    assert status == ["ok", "replayed", "unauthenticated", "unauthenticated"], status
    assert [d["counter"] for d in lines if d.get("status") == "ok"] == [0]  # the genuine message's counter
    summary = lines[-1]
    assert summary["stats"]["unauthenticated"] == 2 and summary["stats"]["replayed"] == 1
    key.write_text("# short\nabcd\n")
    assert main(["decode", str(raw), "--codebook", "paper-90-auth", "--key-file", str(key)]) != 0
    err = capsys.readouterr().err
    assert f"{key}:2: expected 64 hex digits" in err, err
