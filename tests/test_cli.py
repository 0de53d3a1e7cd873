"""The CLI contract: subcommands and flags as the issue spells them, JSON output, errors on stderr."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from protocol_fixtures import HELLO, PAPER90, ROOT

TLOG = ROOT / "tests" / "data" / "mavlink" / "ardusub_rov_real.tlog"


def npulse(*args, check=True):
    proc = subprocess.run([sys.executable, "-m", "npulse", *map(str, args)], capture_output=True, text=True, cwd=ROOT)
    if check and proc.returncode != 0:
        raise AssertionError(f"exit {proc.returncode}: {proc.stderr}")
    return proc


def test_codebook_check_ok(paper90):
    out = npulse("codebook", "check", PAPER90).stdout
    assert paper90.fingerprint in out and "90 symbols" in out
    data = json.loads(npulse("codebook", "check", PAPER90, "--json").stdout)
    assert data["fingerprint"] == paper90.fingerprint and data["valid"] is True


def test_codebook_check_error_names_file_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(PAPER90.read_text().replace("pulses: 66}", "pulses: 65}"))
    proc = npulse("codebook", "check", bad, check=False)
    assert proc.returncode == 1 and proc.stdout == ""
    line = next(i for i, l in enumerate(bad.read_text().splitlines(), 1) if "{name: B," in l)
    assert f"{bad}:{line}: duplicate pulse count 65" in proc.stderr


def test_encode_json_mode1(tmp_path, paper90):
    tl = tmp_path / "tl.csv"
    data = json.loads(npulse("encode", "--codebook", PAPER90, "--mode", "1", "--sensor", "gyroscope", "--axis", "x",
                             "--value", "0.258", "--json", "--timeline", tl).stdout)
    assert data["leds"][0]["symbols"] == list("1142581")
    assert data["leds"][0]["pulses"] == [paper90.digit(int(d)).pulses for d in "1142581"]
    assert data["duration_us"] == sum(p * 2000 + 10000 for p in data["leds"][0]["pulses"])
    rows = list(csv.reader(tl.open()))
    assert rows[0] == ["led", "t_us", "level"] and len(rows) - 1 == data["edges"]


def test_encode_hello_text():
    out = npulse("encode", "--codebook", HELLO, "--mode", "1", "--message", "HELLO").stdout
    assert "29 t_p + 5B" in out and "108.0 ms per copy" in out


@pytest.mark.parametrize("scheme", ["fixed", "dynamic", "ascii"])
def test_encode_schemes_mode2(scheme):
    data = json.loads(npulse("encode", "--codebook", PAPER90, "--mode", "2", "--sensor", "accelerometer",
                             "--value", "0.1,-9.81,0.5", "--scheme", scheme, "--json").stdout)
    assert [len(l["symbols"]) for l in data["leds"]] == [6, 6, 6, 1]


def test_encode_optimized_without_weights_fails():
    proc = npulse("encode", "--codebook", PAPER90, "--mode", "3", "--scheme", "optimized", check=False)
    assert proc.returncode == 1 and "weights" in proc.stderr


@pytest.mark.parametrize("args,needle", [
    (["--mode", "1", "--sensor", "gyroscope", "--axis", "x", "--value", "nan"], "cannot encode nan"),
    (["--mode", "1", "--sensor", "gyroscope", "--axis", "x", "--value", "1e12"], "beyond float5"),
    (["--mode", "1", "--sensor", "sonar", "--axis", "x", "--value", "1"], "no sensor"),
    (["--mode", "1", "--message", "Hello world"], "no symbol for ' '"),
    (["--mode", "2", "--sensor", "gyroscope", "--value", "1,2"], "mode 2 needs"),
])
def test_encode_errors(args, needle):
    proc = npulse("encode", "--codebook", PAPER90, *args, check=False)
    assert proc.returncode == 1 and needle in proc.stderr, proc.stderr


def test_codebook_optimize_real_log(tmp_path):
    out = tmp_path / "opt.yaml"
    report = json.loads(npulse("codebook", "optimize", PAPER90, "--corpus", TLOG, "-o", out, "--limit", "2000",
                               "--json").stdout)
    assert report["mean_message_us_after"] < report["mean_message_us_before"]
    assert json.loads(npulse("codebook", "check", out, "--json").stdout)["fingerprint"] == report["fingerprint"]


def test_figures(tmp_path):
    npulse("figures", "fig4", "-o", tmp_path / "fig4.png", "--csv", tmp_path / "fig4.csv")
    rows = list(csv.DictReader((tmp_path / "fig4.csv").open()))
    assert len(rows) == 1001
    r90 = rows[90]
    assert float(r90["fixed_ms"]) == pytest.approx(90 * 90 * 2.0)
    assert float(r90["dynamic_ms"]) == pytest.approx(90 * (91 / 2 * 2.0 + 10.0))
    assert float(r90["optimized_ms"]) < float(r90["dynamic_ms"])
    npulse("figures", "fig3", "-o", tmp_path / "fig3.png", "--csv", tmp_path / "fig3.csv")
    assert (tmp_path / "fig3.png").stat().st_size > 10_000
    fig3 = list(csv.DictReader((tmp_path / "fig3.csv").open()))
    assert {r["scheme"] for r in fig3} == {"fixed", "dynamic"}
    assert sum(1 for r in fig3 if r["scheme"] == "dynamic" and r["level"] == "1") == 29


def test_codegen_check_passes_on_the_tree():
    fast = sorted(f"codebooks/fast/{p.name}" for p in (Path(__file__).resolve().parents[1] / "codebooks" / "fast").glob("*.yaml"))
    out = npulse("codegen", "--check", "--firmware-codebook", "codebooks/paper-90.yaml",
                 "codebooks/paper-90.yaml", "codebooks/paper-90-checked.yaml", "codebooks/paper-90-auth.yaml",
                 "codebooks/paper-90-drones.yaml", "codebooks/examples/hello.yaml", *fast).stdout
    assert "up to date" in out


def _free_udp_port() -> int:
    """A UDP port on loopback that no one holds now (the OS picks it), so parallel test workers never
    share a fixed port."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_demo_runs(tmp_path):
    proc = npulse("demo", "--seed", "3", "--log-seconds", "3", "--transmitter", "model", "-o", tmp_path,
                  "--mavlink-out", f"udpout:127.0.0.1:{_free_udp_port()}")
    out = proc.stdout
    assert "seed 3" in out and "timeline model" in out
    assert "MAR 100.00 %" in out and "1 heard back on loopback" in out
    assert (tmp_path / "report.md").is_file() and (tmp_path / "values.png").is_file()


def test_usage_errors_exit_2():
    assert npulse("encode", check=False).returncode == 2
    assert npulse("nonsense", check=False).returncode == 2
