"""The host link over a serial port: the stand-in transmitter (SPEC.md Sect. 6), the bridge's
client (ACKs, retries, NAKs, BUSY, bounded queue) and a pseudo-terminal that closes and reappears."""

from __future__ import annotations

import json
import time

import pytest

from _bridgehelpers import CB, REAL_TLOG, FakeClock, LoopbackPort, run_cli, wait_until
from npulse.host.bridge.link import PRIO_EVENT, LinkSender
from npulse.host.bridge.standin import PtyTransmitter, StandIn
from npulse.protocol.hostlink import Cmd, FrameReader, Result, cobs_encode, crc16, encode_frame

TIMING = dict(pulse_period_us=2000, pulse_on_us=1000, symbol_off_periods=5, message_gap_periods=15,
              transmission_gap_periods=50, redundancy=3, online_period_ms=3000)


def _replies(data: bytes):
    return FrameReader().feed(data)


def _acks(data: bytes):
    return [(f.body["type"], f.body["seq"], f.body["result"]) for f in _replies(data) if f.type == Cmd.ACK]


def _raw_frame(kind: int, seq: int, body: bytes) -> bytes:
    payload = bytes([kind, seq]) + body
    return cobs_encode(payload + crc16(payload).to_bytes(2, "little")) + b"\x00"


# -- the stand-in, byte level ---------------------------------------------------------------------

def test_standin_acks_every_command_and_reports_status():
    s = StandIn(CB, time_scale=0)
    wire = (encode_frame(Cmd.SET_MODE, 1, mode=1, scheme=0) + encode_frame(Cmd.SET_TIMING, 2, **TIMING)
            + encode_frame(Cmd.SEND_VALUE1, 3, sensor=1, axis=1, value=0.258)
            + encode_frame(Cmd.SEND_VALUE3, 4, sensor=2, x=0.12, y=-9.81, z=0.53)
            + encode_frame(Cmd.SEND_PREDEFINED, 5, mode=1, count=1, symbols=[CB.index_of["LOW_BATTERY"]])
            + encode_frame(Cmd.SEND_SYMBOLS, 6, led_mask=0b0101, count=2, symbols=[CB.index_of["H"], CB.index_of["I"]])
            + encode_frame(Cmd.QUERY_STATUS, 7))
    out = s.feed(wire)
    assert _acks(out) == [(int(k), seq, 0) for seq, k in enumerate(
        [Cmd.SET_MODE, Cmd.SET_TIMING, Cmd.SEND_VALUE1, Cmd.SEND_VALUE3, Cmd.SEND_PREDEFINED, Cmd.SEND_SYMBOLS,
         Cmd.QUERY_STATUS], start=1)]
    status = [f for f in _replies(out) if f.type == Cmd.STATUS]
    assert len(status) == 1 and status[0].seq == 7
    st = status[0].body
    assert st["fingerprint"] == int(CB.fingerprint, 16)
    assert st["mode"] == 1 and st["scheme"] == 0 and st["frames_ok"] == 7 and st["frames_rejected"] == 0
    labels = [a.transmission.label for a in s.accepted]
    assert labels == ["gyroscope x = 0.258", "accelerometer x=0.12, y=-9.81, z=0.53", "Low battery", "H I"]
    assert s.accepted[3].transmission.per_led == (("H", "I"), (), ("H", "I"), ())
    assert s.timeline().transmission_starts == sorted(s.timeline().transmission_starts)


def test_standin_rejects_malformed_frames():
    s = StandIn(CB, time_scale=0)
    good = encode_frame(Cmd.QUERY_STATUS, 9)
    bad_crc = bytearray(encode_frame(Cmd.SET_MODE, 1, mode=1, scheme=0))
    bad_crc[-2] ^= 0x01
    unknown = _raw_frame(0x42, 3, b"\x01")
    short_body = _raw_frame(int(Cmd.SEND_VALUE1), 4, b"\x01\x01\x00")
    bad_value = encode_frame(Cmd.SEND_VALUE1, 5, sensor=9, axis=1, value=1.0)
    nan_value = encode_frame(Cmd.SEND_VALUE1, 6, sensor=1, axis=1, value=float("nan"))
    not_message = encode_frame(Cmd.SEND_PREDEFINED, 7, mode=1, count=1, symbols=[CB.index_of["A"]])
    bad_mode = encode_frame(Cmd.SET_MODE, 8, mode=7, scheme=0)
    bad_cobs = b"\x05\x01\x02\x00"
    junk = bytes(range(1, 200))  # no delimiter for too long
    out = s.feed(bytes(bad_crc) + unknown + short_body + bad_value + nan_value + not_message + bad_mode + bad_cobs
                 + junk + b"\x00" + good)
    assert _acks(out) == [(0x42, 3, Result.UNKNOWN_COMMAND), (int(Cmd.SEND_VALUE1), 4, Result.BAD_LENGTH),
                          (int(Cmd.SEND_VALUE1), 5, Result.BAD_VALUE), (int(Cmd.SEND_VALUE1), 6, Result.BAD_VALUE),
                          (int(Cmd.SEND_PREDEFINED), 7, Result.BAD_VALUE), (int(Cmd.SET_MODE), 8, Result.BAD_VALUE),
                          (int(Cmd.QUERY_STATUS), 9, Result.OK)]
    st = [f for f in _replies(out) if f.type == Cmd.STATUS][0].body
    assert st["frames_rejected"] == s.frames_rejected == 5  # crc, unknown, length, cobs, no delimiter
    assert s.accepted == []


def test_standin_busy_and_duplicate_retry():
    clock = FakeClock()
    s = StandIn(CB, clock=clock, queue_max=2)
    f = [encode_frame(Cmd.SEND_VALUE1, k, sensor=1, axis=1, value=float(k)) for k in range(4)]
    assert _acks(s.feed(f[0] + f[1] + f[2])) == [(3, 0, 0), (3, 1, 0), (3, 2, Result.BUSY)]
    assert _acks(s.feed(f[1])) == [(3, 1, 0)]  # the same command again: a lost ACK, not sent twice
    assert s.duplicates == 1 and len(s.accepted) == 2
    clock.advance(10)  # both transmissions done
    assert _acks(s.feed(f[2])) == [(3, 2, 0)]
    assert s.status_fields()["transmissions"] == 2 and s.status_fields()["queue"] == 1


# -- the client on a loopback port (fake clock) ---------------------------------------------------

def _sender(port, clock, **kw):
    kw.setdefault("ack_timeout_s", 0.5)
    return LinkSender("loop", CB, open_port=lambda url, baud: port, clock=clock, **kw)


def _pump_for(sender, clock, seconds, dt=0.05):
    for _ in range(int(seconds / dt)):
        sender.pump()
        clock.advance(dt)


def test_client_handshake_then_commands():
    clock = FakeClock()
    s = StandIn(CB, clock=clock, time_scale=0)
    port = LoopbackPort(s)
    tx = _sender(port, clock, mode=2)
    tx.submit(Cmd.SEND_VALUE1, dict(sensor=1, axis=2, value=1.5), "v")
    _pump_for(tx, clock, 0.5)
    assert tx.idle and tx.stats["acked"] == 4 and tx.stats["status"] == 1
    assert tx.last_status["fingerprint"] == int(CB.fingerprint, 16) and tx.stats["fingerprint_mismatch"] == 0
    kinds = [f.type for f in FrameReader().feed(bytes(port.written))]
    assert kinds == [Cmd.QUERY_STATUS, Cmd.SET_MODE, Cmd.SET_TIMING, Cmd.SEND_VALUE1]
    assert s.mode == 2 and [a.transmission.label for a in s.accepted] == ["gyroscope y = 1.5"]


def test_client_retries_on_lost_ack_then_gives_up():
    clock = FakeClock()
    s = StandIn(CB, clock=clock, time_scale=0)
    port = LoopbackPort(s, drop_replies=4)  # handshake ACKs lost: 3 handshake frames + 1 retry
    tx = _sender(port, clock, retries=3, set_timing=True)
    tx.submit(Cmd.SEND_VALUE1, dict(sensor=1, axis=1, value=2.0))
    _pump_for(tx, clock, 5)
    assert tx.idle and tx.stats["timeouts"] >= 3 and tx.stats["resends"] >= 3
    assert len(s.accepted) == 1  # resent with the same seq: executed once
    silent = LoopbackPort(None)
    tx2 = _sender(silent, clock, retries=2, set_timing=False)
    tx2.submit(Cmd.SEND_VALUE1, dict(sensor=1, axis=1, value=2.0))
    _pump_for(tx2, clock, 10)
    assert tx2.idle and tx2.stats["dropped_timeout"] == 3  # 2 handshake commands + the value, 3 tries each
    assert tx2.stats["frames_sent"] == 9


def test_client_nak_is_not_retried_and_busy_is():
    clock = FakeClock()
    s = StandIn(CB, clock=clock, queue_max=1)
    port = LoopbackPort(s)
    warnings = []
    tx = _sender(port, clock, busy_delay_s=0.25, busy_retries=100, on_warning=warnings.append)
    tx.submit(Cmd.SEND_VALUE1, dict(sensor=99, axis=1, value=1.0), "bad sensor")
    tx.submit(Cmd.SEND_VALUE1, dict(sensor=1, axis=1, value=1.0))
    tx.submit(Cmd.SEND_VALUE1, dict(sensor=1, axis=1, value=2.0))
    _pump_for(tx, clock, 3)
    assert tx.stats["nak"] == 1 and tx.nak_results[Result.BAD_VALUE] == 1 and tx.stats["dropped_nak"] == 1
    assert any("BAD_VALUE" in w for w in warnings)
    assert tx.stats["busy"] >= 1  # the second value waited for the first transmission (~0.6 s)
    assert tx.idle and [a.body["value"] for a in s.accepted] == [1.0, 2.0]


def test_queue_bound_keeps_events_and_newest_values():
    clock = FakeClock()
    tx = LinkSender("nowhere", CB, queue_max=4, clock=clock,
                    open_port=lambda url, baud: (_ for _ in ()).throw(OSError("no such port")))
    for k in range(10):
        tx.submit(Cmd.SEND_VALUE1, dict(sensor=1, axis=1, value=float(k)), f"v{k}")
        if k == 3:
            tx.submit(Cmd.SEND_PREDEFINED, dict(mode=1, count=1, symbols=[14]), "low", PRIO_EVENT)
        _pump_for(tx, clock, 0.2)
    assert len(tx.queue) == 4
    assert [c.label for c in tx.queue] == ["low", "v7", "v8", "v9"]
    assert tx.stats["dropped_queue_full"] == 7 and tx.stats["open_failures"] >= 3
    # a queue full of events drops its oldest event, and a new value is dropped in favour of them
    for k in range(5):
        tx.submit(Cmd.SEND_PREDEFINED, dict(mode=1, count=1, symbols=[14 + k]), f"e{k}", PRIO_EVENT)
    tx.submit(Cmd.SEND_VALUE1, dict(sensor=1, axis=1, value=0.0), "late value")
    assert [c.label for c in tx.queue] == ["e1", "e2", "e3", "e4"]


def test_backoff_is_exponential_and_bounded():
    clock = FakeClock()
    opens = []

    def fail(url, baud):
        opens.append(clock())
        raise OSError("gone")

    tx = LinkSender("gone", CB, clock=clock, open_port=fail, backoff_min_s=0.1, backoff_max_s=1.0)
    _pump_for(tx, clock, 6, dt=0.01)
    gaps = [b - a for a, b in zip(opens, opens[1:])]
    assert gaps[:4] == pytest.approx([0.1, 0.2, 0.4, 0.8], abs=0.015)
    assert len(gaps) > 5 and gaps[4:] == pytest.approx([1.0] * len(gaps[4:]), abs=0.015)


# -- a real pseudo-terminal -----------------------------------------------------------------------

def test_pty_end_to_end_and_port_reappearing(tmp_path):
    link = str(tmp_path / "ttyNPULSE")
    s = StandIn(CB, time_scale=0)
    pty = PtyTransmitter(s, link)
    warnings = []
    tx = LinkSender(link, CB, ack_timeout_s=0.3, backoff_min_s=0.05, backoff_max_s=0.4, on_warning=warnings.append)
    try:
        tx.submit(Cmd.SEND_VALUE1, dict(sensor=4, axis=1, value=0.125), "before")
        assert wait_until(lambda: tx.idle, 5, pump=tx.pump)
        assert tx.stats["acked"] == 4 and len(s.accepted) == 1
        pty.close()  # the port vanishes
        for k in range(12):
            tx.submit(Cmd.SEND_VALUE1, dict(sensor=4, axis=2, value=float(k)), f"gone {k}")
        assert wait_until(lambda: tx.stats["port_errors"] >= 1 and tx.stats["open_failures"] >= 1, 5, pump=tx.pump)
        assert len(tx.queue) == tx.queue_max and tx.stats["dropped_queue_full"] == 12 - tx.queue_max
        pty = PtyTransmitter(s, link)  # a new pty at the same path
        assert wait_until(lambda: tx.idle, 10, pump=tx.pump)
        assert tx.stats["opens"] == 2 and tx.stats["status"] == 2
        values = [a.body["value"] for a in s.accepted]
        # the newest queue_max values survived the outage, in order
        assert values == [0.125] + [float(k) for k in range(12 - tx.queue_max, 12)]
        assert any("lost" in w for w in warnings) and any("reopened" in w for w in warnings)
    finally:
        tx.close()
        pty.close(unlink=True)


def test_bridge_cli_serial_matches_sim(tmp_path):
    """The bridge on the real log to the stand-in over a pty: the transmissions it accepted are the
    ones ``--sim`` writes for the same input."""
    link = str(tmp_path / "tty")
    s = StandIn(CB, time_scale=0)
    pty = PtyTransmitter(s, link)
    try:
        rc, so, se = run_cli(["bridge", "--mavlink", REAL_TLOG, "--fast", "--duration", "20", "--serial", link,
                              "--json", "-q", "--ack-timeout", "0.3", "--settle", "0"])
    finally:
        pty.close(unlink=True)
    assert rc == 0, se
    summary = json.loads(so.splitlines()[-1])
    assert summary["link"]["acked"] == summary["sent"] + 3 and summary["link"]["queued"] == 0
    assert summary["link"]["transmitter"]["fingerprint"] == int(CB.fingerprint, 16)
    rc, so, se = run_cli(["bridge", "--mavlink", REAL_TLOG, "--fast", "--duration", "20", "--sim", tmp_path / "sim",
                          "-q"])
    sent = json.loads((tmp_path / "sim" / "sent.json").read_text())["transmissions"]
    assert [a.transmission.per_led for a in s.accepted] == [tuple(tuple(m) for m in t["per_led"]) for t in sent]


def test_sigint_stops_cleanly_with_summary(tmp_path):
    import signal
    import subprocess
    import sys

    from _bridgehelpers import ROOT, free_udp_port

    port = free_udp_port()
    code = ("import sys; sys.path.insert(0, %r); from _bridgehelpers import parser; "
            "a = parser().parse_args(sys.argv[1:]); sys.exit(a.func(a))" % str(ROOT / "tests" / "bridge"))
    p = subprocess.Popen([sys.executable, "-c", code, "bridge", "--mavlink", f"udpin:127.0.0.1:{port}",
                          "--sim", str(tmp_path / "out")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = p.stderr.readline()  # blocks until the bridge says it is ready (imports take seconds on a busy box)
        assert first.startswith("npulse bridge: ready: reading udpin:"), first
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, err
    assert "summary:" in out and "interrupted" in out and "Traceback" not in err
    assert (tmp_path / "out" / "sent.json").exists()


def test_settle_delays_the_first_frame_after_open():
    clock = FakeClock()
    s = StandIn(CB, clock=clock, time_scale=0)
    port = LoopbackPort(s)
    tx = _sender(port, clock, settle_s=2.0)
    tx.submit(Cmd.SEND_VALUE1, dict(sensor=1, axis=1, value=1.0))
    _pump_for(tx, clock, 1.9)
    assert tx.stats["opens"] == 1 and port.written == b""
    _pump_for(tx, clock, 0.5)
    assert tx.idle and len(s.accepted) == 1


def test_client_refused_set_timing_names_the_firmware_rule(tmp_path):
    """Issue 14: the firmware answers a SET_TIMING outside its rule (an edge grid under 50 µs) only
    with BAD_VALUE; the bridge's warning names the reason (firmware_timing_problem)."""
    from npulse.host.bridge import standin
    from npulse.protocol.codebook import load_codebook
    from npulse.protocol.hostlink import firmware_timing_problem
    from _bridgehelpers import ROOT

    text = (ROOT / "codebooks" / "fast" / "paper-90-tp100us.yaml").read_text()
    text = text.replace("pulse_period_us: 100", "pulse_period_us: 80").replace("pulse_on_us: 50", "pulse_on_us: 40")
    (tmp_path / "tp80.yaml").write_text(text.replace("name: paper-90-tp100us", "name: test-tp80us"))
    cb = load_codebook(tmp_path / "tp80.yaml")

    class FirmwareRule(StandIn):  # the firmware's SET_TIMING rule (the stand-in accepts any valid link)
        def _execute(self, cmd, seq, body, now):
            if cmd == Cmd.SET_TIMING and firmware_timing_problem(body["pulse_period_us"], body["pulse_on_us"]):
                raise standin._BadValue("edge grid")
            return super()._execute(cmd, seq, body, now)

    clock = FakeClock()
    warnings = []
    tx = LinkSender("loop", cb, open_port=lambda url, baud: LoopbackPort(FirmwareRule(cb, clock=clock)), clock=clock,
                    ack_timeout_s=0.5, set_timing=True, on_warning=warnings.append)
    _pump_for(tx, clock, 2)
    assert tx.nak_results[Result.BAD_VALUE] == 1, tx.summary()
    w = [w for w in warnings if "SET_TIMING" in w]
    assert w and "BAD_VALUE: edge grid gcd(t_on, t_p - t_on) = 40 us < 50 us" in w[0], warnings
