"""The wheel is self-contained (issue 18): build it from the checkout, install it (no editable link)
into a fresh venv, and run the commands a new user runs from a folder that is not the checkout.

No network: the wheel is built with ``--no-build-isolation`` (setuptools and wheel come with the
``test`` extra) and installed with ``--no-deps --no-index``; the new venv sees this venv's
dependencies through a ``.pth`` line (a plain path: the editable install's finder in this venv is not
activated there, so ``import npulse`` can only find the installed wheel, which the test checks).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

from protocol_fixtures import ROOT


def _run(cmd, cwd, env=None, check=True, timeout=900):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, env=env, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"{cmd}: exit {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc


@pytest.fixture(scope="module")
def wheel_env(tmp_path_factory):
    base = tmp_path_factory.mktemp("wheel")
    dist = base / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index", "-q",
          "-w", dist, ROOT], cwd=base)
    (whl,) = dist.glob("npulse-*.whl")
    env_dir = base / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    py = env_dir / "bin" / "python"
    purelib = _run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=base).stdout.strip()
    Path(purelib, "_npulse_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "--no-index", "-q", whl], cwd=base)
    work = base / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NPULSE_REFERENCE_DIR")}
    return {"whl": whl, "py": py, "npulse": env_dir / "bin" / "npulse", "work": work, "env": env,
            "purelib": Path(purelib)}


def test_wheel_holds_the_data_license_and_typing_marker(wheel_env):
    names = set(zipfile.ZipFile(wheel_env["whl"]).namelist())
    for n in ("npulse/py.typed", "npulse/data/codebooks/paper-90.yaml", "npulse/data/codebooks/examples/hello.yaml",
              "npulse/data/codebooks/paper-90-checked.yaml", "npulse/data/codebooks/fast/paper-90-tp500us.yaml",
              "npulse/data/codebooks/layouts/uav-kite.yaml", "npulse/data/codebooks/layouts/lab-panel.yaml",
              "npulse/data/mavlink/ardusub_rov_real.tlog",
              "npulse/data/reference/evk4_events_per_blink_period.csv", "npulse/host/learn/pointnet-leds.npz",
              "npulse-0.1.0.dist-info/licenses/LICENSE"):
        assert n in names, n
    meta = zipfile.ZipFile(wheel_env["whl"]).read("npulse-0.1.0.dist-info/METADATA").decode()
    assert "License-Expression: MIT" in meta and "Author: npulse developers" in meta and "Classifier: " in meta
    assert 'Requires-Dist: matplotlib>=3.8; extra == "plots"' in meta
    assert "opencv-python-headless" in meta and 'extra == "pose"' in meta
    core = [l for l in meta.splitlines() if l.startswith("Requires-Dist:") and "extra ==" not in l]
    assert not any("matplotlib" in l or "opencv" in l for l in core), core


def test_installed_package_is_the_wheel_not_the_checkout(wheel_env):
    out = _run([wheel_env["py"], "-c", "import npulse, npulse.host, npulse.data as d; "
                "print(npulse.__file__); print(npulse.host.__file__); print(d.data_file('codebook', 'paper-90'))"],
               cwd=wheel_env["work"], env=wheel_env["env"]).stdout.split()
    for p in out:
        assert Path(p).is_relative_to(wheel_env["purelib"]), p


def test_encode_by_codebook_name(wheel_env):
    w = wheel_env
    out = _run([w["npulse"], "encode", "--codebook", "paper-90", "--mode", "1", "--sensor", "gyroscope", "--axis", "x",
                "--value", "0.258", "--json"], cwd=w["work"], env=w["env"]).stdout
    rep = json.loads(out)
    assert rep["codebook"] == "paper-90" and rep["duration_us"] == 184_000
    out = _run([w["npulse"], "codebook", "check", "hello"], cwd=w["work"], env=w["env"]).stdout
    assert "hello" in out
    out = _run([w["npulse"], "codebook", "check", "paper-90-tp500us"], cwd=w["work"], env=w["env"]).stdout
    assert "paper-90-tp500us" in out


def test_calibrate_report_from_the_shipped_reference(wheel_env):
    w = wheel_env
    out = _run([w["npulse"], "calibrate", "--report", "--quick", "--json"], cwd=w["work"], env=w["env"]).stdout
    rep = json.loads(out)
    assert rep["reference"] == "evk4_events_per_blink_period.csv" and len(rep["rows"]) == 60
    # the file came from the wheel: with the shipped copy gone the command says what is missing
    ref = w["purelib"] / "npulse" / "data" / "reference" / "evk4_events_per_blink_period.csv"
    hidden = ref.with_suffix(".hidden")
    ref.rename(hidden)
    try:
        p = _run([w["npulse"], "calibrate", "--report", "--quick"], cwd=w["work"], env=w["env"], check=False)
    finally:
        hidden.rename(ref)
    assert p.returncode == 1 and "cannot find evk4_events_per_blink_period.csv" in p.stderr


def test_pose_with_a_shipped_layout_by_name(wheel_env):
    w = wheel_env
    _run([w["npulse"], "simulate", "uav-mode3", "--seed", "7", "--duration", "0.35", "-o", "m3.raw"],
         cwd=w["work"], env=w["env"])
    out = _run([w["npulse"], "pose", "m3.raw", "--layout", "uav-kite", "--json"], cwd=w["work"], env=w["env"]).stdout
    summary = json.loads(out.splitlines()[-1])
    assert summary["summary"] and summary["good"] >= 1 and summary["layout"].endswith("uav-kite.yaml")


def test_demo_from_another_folder(wheel_env):
    w = wheel_env
    proc = _run([w["npulse"], "demo", "--log-seconds", "3", "-o", "report"], cwd=w["work"], env=w["env"])
    assert "ardusub_rov_real.tlog" in proc.stdout and "MAR 100.00 %" in proc.stdout
    # the firmware sources are not in the wheel: the demo says why it uses the timeline model
    assert "firmware sources are not here" in proc.stdout
    # the warnings are named, not just counted
    import re

    assert re.search(r"receiver warnings: none|receiver warnings \(\d+\): \w", proc.stdout), proc.stdout[-800:]
    assert (w["work"] / "report" / "report.md").is_file() and (w["work"] / "report" / "values.png").is_file()


def test_missing_extras_are_named(wheel_env, tmp_path):
    """Without OpenCV / matplotlib (made unimportable here) the error names the pip extra."""
    w = wheel_env
    block = tmp_path / "block"
    (block / "matplotlib").mkdir(parents=True)
    (block / "cv2.py").write_text("raise ImportError('hidden by the test')\n")
    (block / "matplotlib" / "__init__.py").write_text("raise ImportError('hidden by the test')\n")
    env = dict(w["env"], PYTHONPATH=str(block))
    p = _run([w["npulse"], "pose", "nothing.raw", "--layout", "uav-kite"], cwd=w["work"], env=env, check=False)
    assert p.returncode == 1 and "npulse pose: error:" in p.stderr and "pip install 'npulse[pose]'" in p.stderr
    p = _run([w["npulse"], "figures", "fig4", "-o", "f.png"], cwd=w["work"], env=env, check=False)
    assert p.returncode == 1 and "pip install 'npulse[plots]'" in p.stderr and "Traceback" not in p.stderr
    p = _run([w["npulse"], "encode", "--codebook", "paper-90", "--mode", "3"], cwd=w["work"], env=env)
    assert "LED 1" in p.stdout  # the core commands need neither
