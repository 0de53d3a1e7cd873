"""Live operation: ``npulse receive dv://`` from ``npulse replay --realtime``; drops counted exactly; Ctrl-C -> 130."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest

from _livehelpers import PAPER90_YAML, decode_json, free_tcp_port, make_scene, npulse

pytest.importorskip("dv_processing")


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("lr")
    sent, ev, path = make_scene(tmp)
    items, summary = decode_json(["receive", path, "--codebook", PAPER90_YAML, "--json"])
    return ev, path, items, summary


def _replay(path, port, *extra):
    p = subprocess.Popen([sys.executable, "-m", "npulse.host.cli", "replay", str(path), "--to",
                          f"dv://127.0.0.1:{port}", "--json", *extra], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().startswith("listening on dv://"), p.stderr.read()
    return p


def _strip(items):
    return [{k: v for k, v in i.items() if k not in ("latency_us", "wall_ms")} for i in items]


def test_receive_live_from_dv_realtime(scene):
    ev, path, want, _ = scene
    port = free_tcp_port()
    p = _replay(path, port, "--realtime")
    try:
        items, s = decode_json(["receive", f"dv://127.0.0.1:{port}", "--codebook", PAPER90_YAML, "--json"])
        out, err = p.communicate(timeout=120)
    finally:
        p.kill()
    assert p.returncode == 0, err
    assert _strip(items) == _strip(want)  # every message, as from the file
    live = s["live"]
    assert live["received_events"] == len(ev) and live["dropped_events"] == 0
    assert s["receiver"]["events"] == len(ev)
    lat = s["latency"]
    assert lat["n"] == s["receiver"]["messages"] - sum(v for k, v in s["relay"].items() if k.startswith("not_ok"))
    assert all("latency_us" in i and "wall_ms" in i for i in items)
    assert lat["median_wall_ms"] is not None


def test_drops_are_counted_exactly(scene):
    ev, path, _, _ = scene
    port = free_tcp_port()
    p = _replay(path, port, "--batch-us", "20000", "--realtime", "--speed", "10")
    try:
        # a buffer of 64 events, far less than one 10 ms packet burst: the reader drops the oldest
        items, s = decode_json(["receive", f"dv://127.0.0.1:{port}", "--codebook", PAPER90_YAML, "--json",
                                "--max-buffer-events", "64"])
        p.communicate(timeout=120)
    finally:
        p.kill()
    live = s["live"]
    assert live["received_events"] == len(ev)
    assert live["received_events"] == s["receiver"]["events"] + live["dropped_events"]
    print("dropped", live)


def test_ctrl_c_prints_counters_and_exits_130(scene):
    ev, path, _, _ = scene
    port = free_tcp_port()
    rp = _replay(path, port, "--realtime")
    # a buffer for the whole scene: under load a receiver that drops may publish its first item only
    # at the stream's end and exit 0 before the signal lands; with no drops the backlog keeps it running
    p = subprocess.Popen([sys.executable, "-m", "npulse.host.cli", "receive", f"dv://127.0.0.1:{port}",
                          "--codebook", str(PAPER90_YAML), "--max-buffer-events", str(10 * len(ev))],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = p.stdout.readline()  # the first published item: it is running
        assert " s  " in first, p.stderr.read()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    finally:
        p.kill()
        rp.kill()
    assert p.returncode == 130, (first, out[-500:], err)
    assert "npulse receive: interrupted" in err
    assert "summary:" in out and "live:" in out and "dropped" in out
