"""``npulse simulate / decode / eval --codebook FILE`` with the fast codebooks (issue 14, item 3):
the whole CLI path through real files and subprocesses."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FAST = ROOT / "codebooks" / "fast"


def npulse(*argv, check=True):
    r = subprocess.run([sys.executable, "-m", "npulse", *map(str, argv)], capture_output=True, text=True, cwd=ROOT)
    if check:
        assert r.returncode == 0, r.stderr
    return r


def test_simulate_then_decode_with_a_fast_codebook(tmp_path):
    cb = FAST / "paper-90-tp500us.yaml"
    out = tmp_path / "s.raw"
    summ = json.loads(npulse("simulate", "indoor-dark", "--seed", "11", "--duration", "0.5", "--codebook", cb,
                             "--sensor-preset", "fast", "-o", out, "--json").stdout)
    assert summ["codebook"] == "paper-90-tp500us" and summ["transmissions"] >= 1
    r = npulse("decode", out, "--codebook", cb, "--json")
    lines = [json.loads(ln) for ln in r.stdout.splitlines() if ln.strip()]
    assert lines  # decoded output (measured, not asserted: MAR is reported in the README)


def test_eval_takes_codebook_and_preset(tmp_path):
    r = npulse("eval", "indoor-dark", "--seeds", "1", "--duration", "0.4", "--codebook", FAST / "paper-90-tp100us.yaml",
               "--sensor-preset", "fast", "--json")
    d = json.loads(r.stdout)
    assert d["codebook"].endswith("paper-90-tp100us.yaml") and d["sensor_preset"] == "fast"
    assert d["runs"][0]["messages_sent"] >= 1
    bad = npulse("eval", "indoor-dark", "--sensor-preset", "nope", check=False)
    assert bad.returncode != 0 and "unknown sensor preset" in bad.stderr
    bad = npulse("eval", "indoor-dark", "--codebook", tmp_path / "missing.yaml", check=False)
    assert bad.returncode != 0 and "missing.yaml" in bad.stderr


def test_eval_takes_a_shipped_codebook_name():
    """``--codebook paper-90-tp100us`` (a name, as decode and bench take) runs that codebook: in
    0.4 s only its fast link completes a transmission (paper-90's first takes longer than that); an
    unknown name is an error that names the known ones."""
    d = json.loads(npulse("eval", "indoor-dark", "--seeds", "1", "--duration", "0.4", "--codebook",
                          "paper-90-tp100us", "--json").stdout)
    assert d["codebook"] == "paper-90-tp100us"
    assert Path(d["codebook_path"]).name == "paper-90-tp100us.yaml"
    assert d["runs"][0]["messages_sent"] >= 1
    bad = npulse("eval", "indoor-dark", "--codebook", "no-such-codebook", check=False)
    assert bad.returncode != 0 and "no-such-codebook" in bad.stderr and "paper-90-tp500us" in bad.stderr


def test_simulate_takes_a_shipped_codebook_name(tmp_path):
    out = tmp_path / "s.raw"
    summ = json.loads(npulse("simulate", "indoor-dark", "--seed", "3", "--duration", "0.2", "--codebook",
                             "paper-90-tp250us", "-o", out, "--json").stdout)
    assert summ["codebook"] == "paper-90-tp250us"
