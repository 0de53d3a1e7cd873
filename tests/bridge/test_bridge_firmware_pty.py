"""The bridge against the emulated transmitter firmware over a pseudo-terminal (issue 7): the simavr
harness serves the real ELF's host link on a pty (``--uart0-pty``, paced to the wall clock), and
``npulse bridge --serial PTY`` replays the real log into it. The handshake (QUERY_STATUS with the
codebook fingerprint, SET_MODE, SET_TIMING) is acknowledged by the firmware, every value the bridge
sent comes out of the firmware's LED edges (reference decoder) as its ``--sim`` twin says, within
float5 precision and on the Python timeline (±10 µs), and garbage written to the pty is rejected and
counted (STATUS ``frames_rejected``) without breaking the commands after it. The pty is closed and
reopened by three clients in turn; the harness survives it.

Skipped without the AVR toolchain / libsimavr (``tests/firmware/fwsim.py: toolchain_missing``)."""

from __future__ import annotations

import csv
import json
import math
import random
import re
import subprocess
import sys
import time

import numpy as np
import pytest

import _fwpty
from _bridgehelpers import CB, REAL_TLOG, ROOT, run_cli

_missing = _fwpty.unavailable()
pytestmark = pytest.mark.skipif(_missing is not None, reason=f"emulated firmware: {_missing}")

if _missing is None:
    import fwsim  # tests/firmware (put on sys.path by _fwpty)
    from npulse.protocol import messages
    from npulse.protocol.generated import Paper90Codec
    from npulse.protocol.hostlink import Cmd, Result, cobs_encode, crc16, encode_frame
    from npulse.protocol.timeline import build_timeline

P = CB.link.leds
TOL_US = 10.0


def _half_unit(x: float) -> float:
    return 0.0 if x == 0 else 0.005 * 10 ** math.floor(math.log10(abs(x)) + 1e-12)


def _bridge(link: str, *extra: str, timeout: float = 40.0) -> tuple[dict, str]:
    """``python -m npulse bridge ... --serial LINK --json -q``: (summary, stderr)."""
    cmd = [sys.executable, "-m", "npulse", "bridge", "--mavlink", str(REAL_TLOG), "--fast", "--serial", link,
           "--settle", "0.05", "--ack-timeout", "0.5", "--json", "-q", *extra]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"bridge failed ({r.returncode}):\n{r.stderr}"
    assert "Traceback" not in r.stderr, r.stderr
    return json.loads(r.stdout.splitlines()[-1]), r.stderr


def _sim_twin(tmp_path, name: str, *extra: str) -> tuple[list[dict], list[np.ndarray]]:
    """The same replay with ``--sim``: (sent.json transmissions, the timeline's edges per LED)."""
    out = tmp_path / name
    rc, _, err = run_cli(["bridge", "--mavlink", REAL_TLOG, "--fast", "--sim", out, "-q", *extra])
    assert rc == 0, err
    sent = json.loads((out / "sent.json").read_text())["transmissions"]
    per: list[list[int]] = [[] for _ in range(P)]
    with open(out / "timeline.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            per[int(row["led"])].append(int(row["t_us"]))
    return sent, [np.array(p, dtype=np.int64) for p in per]


def _segment(edges: list[np.ndarray], lo: float, hi: float) -> list[np.ndarray]:
    return [e[(e >= lo) & (e < hi)] for e in edges]


def _check_handshake(summary: dict, n_sent: int) -> dict:
    link = summary["link"]
    assert n_sent > 0 and summary["sent"] == n_sent
    # QUERY_STATUS, SET_MODE, SET_TIMING and every send acknowledged OK by the firmware
    assert link["acked"] == n_sent + 3, link
    assert link["nak"] == 0 and link["dropped_timeout"] == 0 and link["dropped_busy"] == 0, link
    assert link["dropped_queue_full"] == 0 and link["queued"] == 0, link
    assert link["opens"] == 1 and link["port_errors"] == 0 and link["rx_rejected"] == 0, link
    assert link["status"] == 1 and link["fingerprint_mismatch"] == 0, link
    st = link["transmitter"]
    assert st["fingerprint"] == int(Paper90Codec.FINGERPRINT, 16) == int(CB.fingerprint, 16)
    return link


JUNK_SEED = 7


def _junk() -> list[bytes]:
    """Five things the firmware must reject (each counts once in frames_rejected)."""
    rnd = random.Random(JUNK_SEED)
    bad_crc = bytearray(encode_frame(Cmd.SET_MODE, 99, mode=3, scheme=0))
    bad_crc[-2] = bad_crc[-2] ^ 0x01 or 0x03
    return [bytes(bad_crc),                                               # bad CRC (would queue LED IDs)
            bytes(rnd.randrange(1, 256) for _ in range(30)) + b"\x00",    # garbage
            b"\x05\x01\x02\x00",                                          # COBS block past the end
            bytes(rnd.randrange(1, 256) for _ in range(150)) + b"\x00",   # over 64 bytes
            encode_frame(Cmd.SEND_VALUE1, 98, sensor=1, axis=1, value=5.0)[:5] + b"\x00"]  # truncated


def test_bridge_drives_the_emulated_firmware_over_a_pty(tmp_path):
    _fwpty.build()
    sent1, tl1 = _sim_twin(tmp_path, "sim1", "--duration", "20")
    sent2, tl2 = _sim_twin(tmp_path, "sim2", "--duration", "10", "--mode", "2")
    probe = dict(sensor=5, axis=1, value=12.34)  # the test's own value after the garbage (battery V)
    probe_tx = messages.mode1_value(CB, probe["sensor"], probe["axis"], probe["value"])
    probe_tl = build_timeline(CB, [probe_tx])

    link = str(tmp_path / "ttyNPULSE")
    fw = _fwpty.FirmwarePty(tmp_path, link, eeprom=fwsim.script_bytes(b""))  # blinks only what the host sends
    host = None
    try:
        # 1. the bridge, mode 1: handshake, 7 values
        s1, err1 = _bridge(link, "--duration", "20")
        l1 = _check_handshake(s1, len(sent1))
        assert l1["transmitter"]["frames_ok"] == 1 and l1["transmitter"]["frames_rejected"] == 0
        assert "warning" not in err1, err1
        assert fw.alive

        # 2. our own client: the bridge's SET_MODE took effect, garbage is rejected and counted
        host = _fwpty.HostPort(link)
        st = host.status(1)
        elapsed_ms = (time.monotonic() - fw.t_start) * 1000
        assert st["uptime_ms"] <= elapsed_ms + 5, (st, elapsed_ms)  # paced: emulated time not ahead
        assert st["mode"] == 1 and st["scheme"] == 0
        assert st["frames_ok"] == l1["frames_sent"] + 1 and st["frames_rejected"] == 0, (st, l1)
        junk = _junk()
        host.write(b"".join(junk))
        st2 = host.status(2)
        assert st2["frames_rejected"] == len(junk), st2
        assert st2["frames_ok"] == st["frames_ok"] + 1
        assert [f for f in host.frames if f.seq in (98, 99)] == []  # no reply to any of them
        # a command right after the garbage still works (BUSY while the bridge's values blink: retry)
        deadline = time.monotonic() + 15
        while True:
            _, ack = host.command(Cmd.SEND_VALUE1, 3, **probe)
            if ack.body["result"] != Result.BUSY or time.monotonic() > deadline:
                break
            time.sleep(0.25)
        assert ack.body["result"] == Result.OK, ack
        host.close()
        host = None
        assert fw.alive

        # 3. the bridge again (the port reopened by a third client), mode 2: SEND_VALUE3
        s2, err2 = _bridge(link, "--duration", "10", "--mode", "2")
        l2 = _check_handshake(s2, len(sent2))
        assert l2["transmitter"]["frames_rejected"] == len(junk) and l2["transmitter"]["mode"] == 1

        # 4. a client that closes with its replies unread; the next one flushes them and goes on
        h = _fwpty.HostPort(link)
        h.write(encode_frame(Cmd.QUERY_STATUS, 4))
        h.close()
        time.sleep(0.05)
        host = _fwpty.HostPort(link)
        host.port.reset_input_buffer()
        n_total = len(sent1) + 1 + len(sent2)
        deadline = time.monotonic() + 20
        seq = 10
        while True:
            st3 = host.status(seq)
            seq += 1
            if (st3["queue"] == 0 and st3["transmissions"] >= n_total) or time.monotonic() > deadline:
                break
            time.sleep(0.3)
        assert st3["transmissions"] == n_total and st3["queue"] == 0, st3
        assert st3["mode"] == 2 and st3["frames_rejected"] == len(junk), st3
        # the last one or two may still be blinking: wait for them (their timelines' lengths, G_T, and
        # 0.5 s) in the firmware's own time (STATUS uptime_ms), which lags the wall clock on a busy machine
        tail_us = sum(t["end_us"] - t["start_us"] for t in sent2[-2:]) + 2 * CB.link.G_T
        done_ms = st3["uptime_ms"] + tail_us / 1000 + 500
        deadline = time.monotonic() + 60
        while host.status(seq)["uptime_ms"] < done_ms:
            assert time.monotonic() < deadline, f"the firmware's clock did not reach {done_ms} ms"
            seq = seq + 1 if seq < 250 else 10  # seq is one byte
            time.sleep(0.2)
        host.close()
        host = None
        edges = fw.stop()
    finally:
        if host is not None:
            host.close()
        fw.kill()

    assert not (tmp_path / "ttyNPULSE").exists()  # the harness removed its symlink
    m = re.search(r"\((\S+) s simulated\).*\n.*paced: (\S+) s real time, stopped by a signal", fw.stderr)
    assert m, fw.stderr
    assert float(m.group(1)) <= float(m.group(2)) + 0.01, fw.stderr

    # the LED edges -> reference decoder: one group per transmission, in the order sent
    expected = ([(t, None) for t in sent1] + [(None, probe_tx)] + [(t, None) for t in sent2])
    decoded = fwsim.decode(CB, fwsim.SimEdges(edges, fw.csv, fw.stderr))
    groups = fwsim.group_messages(decoded.messages)
    assert len(groups) == len(expected), [[m.content for m in g] for g in groups]
    assert all(m.status == "ok" for g in groups for m in g), [m for g in groups for m in g if m.status != "ok"]
    starts = [g[0].start_us for g in groups] + [math.inf]
    worst = 0.0
    for k, ((sent, tx), g) in enumerate(zip(expected, groups)):
        per_led = [tuple(m) for m in (sent["per_led"] if sent else tx.per_led)]
        by_led = {led: m for m in g for led in m.leds}
        for led in range(P):
            if per_led[led]:
                assert led in by_led and by_led[led].symbols == per_led[led], (k, led, by_led.get(led), per_led)
        if sent is not None:
            vals = sent["values"]
            if sent["kind"] == "value1":
                got = {by_led[led].content.value for led in range(P)}
                assert len(got) == 1 and all(by_led[led].content.kind == "value1" for led in range(P))
                pairs = [(got.pop(), vals[0])]
            elif sent["kind"] == "value2":
                assert by_led[P - 1].content.kind == "sensor"
                pairs = [(by_led[i].content.value, v) for i, v in enumerate(vals)]
            else:
                pairs = []
            for value, v in pairs:
                assert value == pytest.approx(v["expected"], rel=1e-9, abs=1e-12), (k, value, v)
                assert abs(value - v["sent"]) <= _half_unit(v["sent"]) * (1 + 1e-6) + 1e-12, (k, value, v)
        else:
            got = {m.content.value for m in g}
            assert len(got) == 1 and abs(got.pop() - probe["value"]) <= _half_unit(probe["value"]) * (1 + 1e-6)
        # and the edges of this transmission are the Python timeline's (aligned on its first edge)
        fw_seg = _segment(edges, starts[k] - 500, starts[k + 1] - 500)
        if sent is not None:
            run, tl = (sent1, tl1) if k < len(sent1) else (sent2, tl2)
            i = run.index(sent)
            nxt = run[i + 1]["start_us"] if i + 1 < len(run) else math.inf
            want = _segment(tl, sent["start_us"], nxt)
        else:
            want = list(probe_tl.edges)
        worst = max(worst, fwsim.compare_edges(fw_seg, want, TOL_US))
    assert worst <= 2.0, worst
