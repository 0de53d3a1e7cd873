"""The bridge takes values from one autopilot only (the firmware's source rule, firmware/README.md
"MAVLink input"): a telemetry log with a second vehicle, a GCS and a companion component on the
same link, replayed through the CLI."""

from __future__ import annotations

import json
import struct

import pytest

from _bridgehelpers import run_cli

apm = pytest.importorskip("pymavlink.dialects.v20.common", reason="pymavlink not installed")


def _tlog(path) -> None:
    """5 s: vehicle (1, 1) rolls 0.25 rad, vehicle (2, 1) 0.75, a companion (1, 191) without an
    autopilot heartbeat 1.5; a GCS heartbeat beside them; vehicle 1 sends one ATTITUDE before its
    first heartbeat (roll 1.25)."""
    mavs = {k: apm.MAVLink(None, srcSystem=k[0], srcComponent=k[1]) for k in ((1, 1), (2, 1), (1, 191), (255, 190))}
    out = bytearray()

    def put(t_s: float, key, msg) -> None:
        out.extend(struct.pack(">Q", int(t_s * 1e6)) + msg.pack(mavs[key]))

    put(0.0, (1, 1), apm.MAVLink_attitude_message(0, 1.25, 0, 0, 0, 0, 0))
    for k in range(50):
        t = 0.01 + 0.1 * k
        put(t, (2, 1), apm.MAVLink_heartbeat_message(2, 3, 0, 0, 4, 3))
        put(t, (255, 190), apm.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
        put(t + 0.01, (1, 1), apm.MAVLink_heartbeat_message(2, 3, 0, 0, 4, 3))
        put(t + 0.02, (2, 1), apm.MAVLink_attitude_message(k, 0.75, 0, 0, 0, 0, 0))
        put(t + 0.03, (1, 1), apm.MAVLink_attitude_message(k, 0.25, 0, 0, 0, 0, 0))
        put(t + 0.04, (1, 191), apm.MAVLink_attitude_message(k, 1.5, 0, 0, 0, 0, 0))
    path.write_bytes(bytes(out))


def _run(tmp_path, *extra):
    log = tmp_path / "two.tlog"
    _tlog(log)
    out = tmp_path / "sim"
    rc, so, se = run_cli(["bridge", "--mavlink", log, "--fast", "--period", "0.5", "--fields", "attitude.roll",
                          "--sim", out, "--json", *extra])
    assert rc == 0, se
    summary = json.loads(so.splitlines()[-1])
    sent = json.loads((out / "sent.json").read_text())["transmissions"]
    rolls = {v["expected"] for t in sent for v in t["values"]}
    return summary["mavlink"], rolls


def test_values_only_from_the_first_vehicle(tmp_path):
    """Default: the first vehicle heartbeat (vehicle 2's here) locks; nothing of vehicle 1, the
    companion or the GCS is taken."""
    stats, rolls = _run(tmp_path)
    assert rolls == {0.75}
    assert stats["locked"] == [2, 1]
    assert stats["heartbeats"] == 50 and stats["other_heartbeats"] == 50


def test_first_vehicle_heartbeat_locks(tmp_path):
    stats, rolls = _run(tmp_path, "--mavlink-source", "1")
    assert rolls == {0.25}
    assert stats["locked"] == [1, 1]
    # the ATTITUDE before the lock, vehicle 2's 50 heartbeats and 50 ATTITUDEs, the companion's 50
    assert stats["filtered"] == 1 + 50 + 50 + 50
    assert stats["heartbeats"] == 50


def test_configured_source_takes_the_other_vehicle(tmp_path):
    stats, rolls = _run(tmp_path, "--mavlink-source", "2:1")
    assert rolls == {0.75}
    assert stats["locked"] == [2, 1]


@pytest.mark.parametrize("bad", ["x", "1:y", "300", "0:1", "-1"])
def test_bad_source_is_a_clear_error(tmp_path, bad):
    log = tmp_path / "two.tlog"
    _tlog(log)
    from npulse.host.bridge.errors import BridgeError

    with pytest.raises(BridgeError, match="--mavlink-source"):
        run_cli(["bridge", "--mavlink", log, "--fast", "--mavlink-source", bad, "--sim", tmp_path / "o"])
