"""CLI rough edges of issue 18: output folders checked before a run, numbers that start with '-',
one error prefix, codegen --check on missing files, codebooks and layouts by name, the demo's
--log-seconds, and the eval JSON's mean/std."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest

from protocol_fixtures import ROOT

TLOG = ROOT / "tests" / "data" / "mavlink" / "ardusub_rov_real.tlog"


def npulse(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "npulse", *map(str, args)], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("args, flag", [
    (["figures", "fig4", "-o", "{bad}/f.png"], "-o"),
    (["figures", "fig4", "-o", "{ok}/f.png", "--csv", "{bad}/f.csv"], "--csv"),
    (["encode", "--codebook", "paper-90", "--mode", "3", "--timeline", "{bad}/t.csv"], "--timeline"),
    (["codebook", "optimize", "paper-90", "--corpus", str(TLOG), "-o", "{bad}/o.yaml"], "-o"),
    (["eval", "--table1", "--markdown", "{bad}/t.md"], "--markdown"),
])
def test_missing_output_folder_fails_before_the_run(tmp_path, args, flag):
    bad = tmp_path / "no" / "such"
    argv = [a.format(bad=bad, ok=tmp_path) for a in args]
    proc = npulse(*argv)
    cmd = argv[0]
    assert proc.returncode == 1, proc.stderr
    assert f"npulse {cmd}: error: {flag} {bad}" in proc.stderr and "does not exist" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert "seed" not in proc.stderr  # eval: no run started
    assert not (tmp_path / "f.png").exists()  # figures: nothing drawn when --csv cannot be written


def test_negative_values_are_values_not_options():
    proc = npulse("encode", "--codebook", "paper-90", "--mode", "1", "--sensor", "gyroscope", "--axis", "x",
                  "--value", "-3.3e-05", "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["label"].startswith("gyroscope x = -3.3e-05")
    proc = npulse("encode", "--codebook", "paper-90", "--mode", "2", "--sensor", "accelerometer",
                  "--value", "-0.1,-9.81,0.5", "--json")
    assert proc.returncode == 0, proc.stderr
    assert npulse("encode", "--codebook", "paper-90", "--mode", "1", "-x").returncode == 2  # still an option


def test_errors_have_one_prefix(tmp_path):
    for argv, cmd in ((["info", tmp_path / "missing.raw"], "info"),
                      (["encode", "--codebook", tmp_path / "none.yaml", "--mode", "3"], "encode"),
                      (["decode", tmp_path / "missing.raw", "--codebook", "paper-90"], "decode"),
                      (["demo", "--log-seconds", "0.5"], "demo")):
        proc = npulse(*argv)
        assert proc.returncode == 1 and proc.stderr.startswith(f"npulse {cmd}: error: "), proc.stderr
    usage = npulse("encode", "--codebook", "paper-90", "--mode", "9")
    assert usage.returncode == 2 and "npulse encode: error:" in usage.stderr


def test_demo_log_seconds_too_short_is_a_clear_error(tmp_path):
    proc = npulse("demo", "--log-seconds", "0.5", "-o", tmp_path / "out")
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert "--log-seconds 0.5" in proc.stderr and "every 3 s" in proc.stderr


def test_codegen_check_says_missing_not_drifted(tmp_path):
    shutil.copytree(ROOT / "codebooks", tmp_path / "codebooks")
    argv = ["codegen", "--check", "--root", tmp_path, "--firmware-codebook", "codebooks/paper-90.yaml",
            "codebooks/paper-90.yaml", "codebooks/examples/hello.yaml"]
    proc = npulse(*argv)
    assert proc.returncode == 1 and "missing" in proc.stderr and "drifted" not in proc.stderr, proc.stderr
    gen = npulse(*[a for a in argv if a != "--check"])
    assert gen.returncode == 0, gen.stderr
    assert "up to date" in npulse(*argv).stdout
    f = tmp_path / "protocol" / "generated" / "hello.py"
    f.write_text(f.read_text() + "# edited\n")
    proc = npulse(*argv)
    assert proc.returncode == 1 and "drifted" in proc.stderr and "missing" not in proc.stderr


def test_codebooks_and_layouts_by_name(tmp_path):
    from npulse.data import DataFileError, data_file, names, resolve

    assert data_file("codebook", "paper-90") == ROOT / "codebooks" / "paper-90.yaml"
    assert data_file("codebook", "hello") == ROOT / "codebooks" / "examples" / "hello.yaml"
    assert data_file("layout", "uav-kite") == ROOT / "codebooks" / "layouts" / "uav-kite.yaml"
    assert {"paper-90", "hello"} <= set(names("codebook")) and {"uav-kite", "lab-panel"} <= set(names("layout"))
    with pytest.raises(DataFileError, match="known: "):
        data_file("codebook", "paper-91")
    assert resolve("codebook", "some/dir/x.yaml").as_posix() == "some/dir/x.yaml"  # a path stays a path
    proc = npulse("encode", "--codebook", "paper-91", "--mode", "3")
    assert proc.returncode == 1 and "no shipped codebook named 'paper-91'" in proc.stderr
    for argv in (["codebook", "check", "paper-90"], ["encode", "--codebook", "hello", "--mode", "1", "--message",
                                                     "HELLO"]):
        assert npulse(*argv, cwd=tmp_path).returncode == 0  # from a folder without codebooks/


def test_eval_json_says_mean_and_std():
    proc = npulse("eval", "indoor-dark", "--seeds", "1", "--duration", "1.5", "--json")
    assert proc.returncode == 0, proc.stderr
    row = json.loads(proc.stdout.splitlines()[0])
    assert set(row["SAR"]) == {"mean", "std"} and set(row["MAR"]) == {"mean", "std"}
    assert row["runs"][0]["seed"] == 0


def test_eval_markdown_needs_table1():
    proc = npulse("eval", "indoor-dark", "--markdown", "t.md")
    assert proc.returncode == 1 and "--markdown needs --table1" in proc.stderr
