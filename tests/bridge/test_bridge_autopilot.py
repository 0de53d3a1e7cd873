"""Autopilot logs as bridge sources (issue 18): ArduPilot dataflash .BIN and PX4 ULog .ulg give the
tlog path's field names; anything else is refused; a log with no mapped field warns.

The .BIN and .ulg fixtures are SYNTHETIC (no real ones are at hand): written byte by byte from the
formats' specs by tests/data/mavlink/make_autopilot_logs.py and read here by the real readers
(pymavlink's DFReader, pyulog)."""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _bridgehelpers import BATTERY_TLOG, MAVDATA, REAL_TLOG, run_cli
from npulse.host.bridge.autopilot import (AutopilotLogSource, LogFormatError, dataflash_readings, sniff,
                                          ulog_readings)
from npulse.host.bridge.errors import BridgeError
from npulse.host.bridge.source import MavlinkSource
from npulse.host.telemetry import tlog_readings

BIN = MAVDATA / "ardupilot_synthetic.BIN"
ULG = MAVDATA / "px4_synthetic.ulg"

spec = importlib.util.spec_from_file_location("make_autopilot_logs", MAVDATA / "make_autopilot_logs.py")
gen = importlib.util.module_from_spec(spec)
spec.loader.exec_module(gen)


def test_fixtures_are_what_the_generator_writes(tmp_path):
    gen.write_bin(tmp_path / "a.BIN")
    gen.write_ulg(tmp_path / "a.ulg")
    assert (tmp_path / "a.BIN").read_bytes() == BIN.read_bytes()
    assert (tmp_path / "a.ulg").read_bytes() == ULG.read_bytes()


def test_sniff_tells_logs_by_their_bytes(tmp_path):
    assert sniff(BIN) == "dataflash" and sniff(ULG) == "ulog"
    assert sniff(REAL_TLOG) == "mavlink" and sniff(BATTERY_TLOG) == "mavlink"
    renamed = tmp_path / "px4.tlog"
    renamed.write_bytes(ULG.read_bytes())
    assert sniff(renamed) == "ulog"  # a ULog named .tlog is not parsed as a tlog
    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    with pytest.raises(LogFormatError, match="empty log file"):
        sniff(empty)
    rnd = tmp_path / "random.bin"
    rnd.write_bytes(bytes((i * 2654435761 >> 7) & 0xFF for i in range(20000)))
    with pytest.raises(LogFormatError, match="not a log the bridge reads"):
        sniff(rnd)


def _by_channel(readings):
    out = {}
    for r in readings:
        out.setdefault((r.sensor, r.axis), []).append(r)
    return out


def test_dataflash_fields_units_and_instance_0():
    ch = _by_channel(dataflash_readings(BIN))
    assert len(ch[("gyroscope", "x")]) == 200  # IMU instance 1 not interleaved
    for key, n in ((("attitude", "x"), 200), (("magnetometer", "x"), 100), (("battery", "x"), 40),
                   (("altitude", "x"), 100), (("altitude", "y"), 40)):
        assert len(ch[key]) == n, key
    r = ch[("attitude", "x")][7]
    t = r.time_s - 5.0
    s = gen.hover(t)
    assert r.msg == "ATT" and r.value == pytest.approx(s["roll"], abs=math.radians(0.006))
    g = ch[("gyroscope", "x")][7]
    assert g.msg == "IMU" and g.value == pytest.approx(s["gyro"][0], rel=1e-6)
    assert ch[("magnetometer", "z")][0].value == pytest.approx(41.0)  # 410 mGauss = 41 uT
    b = ch[("battery", "x")][3]
    assert b.value == pytest.approx(gen.hover(b.time_s - 5.0)["volt"], rel=1e-6)
    assert ch[("battery", "z")][0].value == 80.0
    vz = ch[("altitude", "z")][5]
    assert vz.value == pytest.approx(gen.hover(vz.time_s - 5.0)["climb"], abs=1e-6)  # up positive


def test_ulog_fields_units():
    ch = _by_channel(ulog_readings(ULG))
    r = ch[("attitude", "z")][11]
    s = gen.hover(r.time_s - 5.0)
    assert r.msg == "vehicle_attitude" and r.value == pytest.approx(s["yaw"], abs=1e-6)
    assert ch[("attitude", "x")][11].value == pytest.approx(s["roll"], abs=1e-6)
    assert ch[("attitude", "y")][11].value == pytest.approx(s["pitch"], abs=1e-6)
    assert ch[("magnetometer", "z")][0].value == pytest.approx(41.0, rel=1e-6)  # 0.41 G
    assert ch[("battery", "z")][0].value == pytest.approx(80.0, rel=1e-6)  # remaining 0.8
    assert ch[("altitude", "y")][0].value == pytest.approx(112.0)  # alt in mm
    assert ch[("altitude", "x")][0].value == pytest.approx(10.0)  # -z
    times = [r.time_s for rs in ch.values() for r in rs]
    merged = [r.time_s for r in ulog_readings(ULG)]
    assert merged == sorted(merged) and len(merged) == len(times)


def test_same_field_names_as_the_tlog_path():
    from npulse.host.telemetry import FIELDS

    tlog = {(f.sensor, f.axis) for f in FIELDS}  # what the tlog path maps
    assert {(r.sensor, r.axis) for r in tlog_readings(REAL_TLOG, limit=5000)} <= tlog
    df = {(r.sensor, r.axis) for r in dataflash_readings(BIN)}
    ul = {(r.sensor, r.axis) for r in ulog_readings(ULG)}
    assert df == ul == tlog and len(df) == 18  # 6 sensors x 3 axes


@pytest.mark.parametrize("path", [BIN, ULG])
def test_bridge_sends_from_an_autopilot_log(tmp_path, path):
    rc, so, se = run_cli(["bridge", "--mavlink", path, "--fast", "--sim", tmp_path, "--json", "-q"])
    assert rc == 0, se
    s = json.loads(so.splitlines()[-1])
    assert s["mavlink"]["kind"] in ("dataflash", "ulog") and s["mavlink"]["readings"] > 2000
    assert s["mavlink"]["heartbeats"] == 20 and s["sent"] == 7
    sent = json.loads((tmp_path / "sent.json").read_text())
    first = sent["transmissions"][0]["values"][0]
    assert first["name"] == "attitude.roll" or "roll" in str(first)
    assert "Telemetry link lost" not in json.dumps(sent)  # the log's records stand for heartbeats
    assert "warning" not in se


def test_both_logs_of_one_flight_send_the_same_values(tmp_path):
    def values(path, d):
        rc, so, se = run_cli(["bridge", "--mavlink", path, "--fast", "--sim", d, "-q"])
        assert rc == 0, se
        return [v["value"] for t in json.loads((d / "sent.json").read_text())["transmissions"] for v in t["values"]]

    a, b = values(BIN, tmp_path / "a"), values(ULG, tmp_path / "b")
    assert len(a) == len(b) == 7
    assert all(x == pytest.approx(y, abs=2e-3) for x, y in zip(a, b)), (a, b)


def test_a_log_with_no_mapped_field_warns(tmp_path):
    fmts = BIN.read_bytes()[:7 * 89]  # only the FMT records: a valid log with nothing in it
    p = tmp_path / "empty-flight.BIN"
    p.write_bytes(fmts)
    rc, so, se = run_cli(["bridge", "--mavlink", p, "--fast", "--sim", tmp_path / "o", "-q"])
    assert rc == 0 and "npulse bridge: warning:" in se and "yielded no field" in se
    rc, so, se = run_cli(["bridge", "--mavlink", BATTERY_TLOG, "--fast", "--sim", tmp_path / "o2", "-q"])
    assert rc == 0 and "before any vehicle heartbeat" in se  # its one frame has no heartbeat to lock onto
    rc, so, se = run_cli(["bridge", "--mavlink", BATTERY_TLOG, "--fast", "--mavlink-source", "1:1",
                          "--sim", tmp_path / "o3", "-q"])
    assert rc == 0 and "yielded no field" not in se  # that one has a battery reading


def test_other_files_are_refused_with_a_clear_error(tmp_path):
    rnd = tmp_path / "random.bin"
    rnd.write_bytes(bytes((i * 40503 >> 3) & 0xFF for i in range(30000)))
    with pytest.raises(BridgeError, match="not a log the bridge reads"):
        MavlinkSource.open(str(rnd), fast=True)
    proc = subprocess.run([sys.executable, "-m", "npulse", "bridge", "--mavlink", rnd, "--fast", "--sim",
                           tmp_path / "o"], capture_output=True, text=True)
    assert proc.returncode == 1 and proc.stderr.startswith("npulse bridge: error: ") and "Traceback" not in proc.stderr
    bad = tmp_path / "bad.ulg"
    bad.write_bytes(b"ULog\x01\x12\x35\x01garbage")
    with pytest.raises(LogFormatError, match="not a readable ULog"):
        MavlinkSource.open(str(bad), fast=True).poll()


def test_dataflash_garbage_is_counted_not_printed(tmp_path, capfd):
    data = bytearray(BIN.read_bytes())
    data[7 * 89 + 4000: 7 * 89 + 4100] = bytes(100)  # 100 bytes of zeros over records
    p = tmp_path / "holes.BIN"
    p.write_bytes(bytes(data))
    src = MavlinkSource.open(str(p), fast=True)
    got = []
    while not src.eof:
        got += src.poll()
    out, err = capfd.readouterr()
    assert "bad header" not in out + err
    assert src.stats["bad"] >= 50 and src.stats["first_bad_offset"] >= 7 * 89 + 4000
    assert src.stats["readings"] > 2000


def test_ulog_needs_the_ulog_extra(monkeypatch):
    from npulse.host.extras import MissingExtraError

    monkeypatch.setitem(sys.modules, "pyulog", None)
    with pytest.raises(MissingExtraError, match=r"pip install 'npulse\[ulog\]'"):
        list(ulog_readings(ULG))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from([BIN, ULG]), st.lists(st.tuples(st.integers(0, 40_000), st.integers(0, 255)), min_size=1,
                                             max_size=20), st.integers(30, 40_000))
def test_fuzzed_autopilot_logs_never_crash(tmp_path_factory, path, flips, cut):
    data = bytearray(path.read_bytes())
    for off, v in flips:
        data[off % len(data)] = v
    p = tmp_path_factory.mktemp("fz") / path.name
    p.write_bytes(bytes(data[:cut]))
    try:
        src = MavlinkSource.open(str(p), fast=True)
        while not src.eof:
            for x in src.poll():
                assert math.isfinite(x.time_s)
    except BridgeError:
        pass
