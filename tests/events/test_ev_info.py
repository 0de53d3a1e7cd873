"""npulse info: run_info through a tiny parser (the lead wires register() into host/cli.py)."""

import argparse
import json

from npulse.host.events.cli import register


def run(argv):
    ap = argparse.ArgumentParser(prog="npulse")
    register(ap.add_subparsers())
    args = ap.parse_args(argv)
    return args.func(args)


def test_info_text(capsys, sparklers):
    assert run(["info", str(sparklers)]) == 0
    out = capsys.readouterr().out
    assert "evt2 (Prophesee RAW EVT 2.0)" in out
    assert "640x480 (sensor)" in out
    assert "521,252" in out and "35.7 % ON" in out
    assert "913,716,224 .. 913,812,095 us" in out


def test_info_json(capsys, dvx):
    assert run(["info", "--json", str(dvx)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["format"] == "aedat4" and s["events"] == 111_954
    assert s["geometry"] == [320, 240]
    assert abs(s["duration_s"] - 0.589917) < 1e-9
    assert abs(s["rate_ev_per_s"] - 111_954 / 0.589917) < 1e-3
    assert round(100 * s["on_fraction"], 1) == 49.1
    assert s["skipped"]["imus"] > 0 and s["out_of_order"] == 0


def test_info_errors_exit_1(capsys, tmp_path):
    assert run(["info", str(tmp_path / "missing.raw")]) == 1
    err = capsys.readouterr().err
    assert "missing.raw:byte 0:" in err
    p = tmp_path / "odd.raw"
    p.write_bytes(b"% evt 3.0\n% end\n\x00\x80\x05\x00\x03\x20\x01")
    assert run(["info", str(p)]) == 0
    out = capsys.readouterr().out
    assert "truncated_tail_bytes=1" in out and "first at byte 22" in out
    assert run(["info", "--strict", str(p)]) == 1


def test_info_empty_and_format_override(capsys, tmp_path):
    p = tmp_path / "e.raw"
    p.write_bytes(b"\x00\x80")
    assert run(["info", "--format", "evt3", "--json", str(p)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["events"] == 0 and s["rate_ev_per_s"] is None and s["on_fraction"] is None
