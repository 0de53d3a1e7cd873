"""The firmware's checked framing (issue 13): built natively with the tables of
codebooks/paper-90-checked.yaml, LedEdgeGen's check symbol and edges equal the Python timeline's,
edge-exact, for random messages (both the dynamic and the fixed scheme), with the per-kind modulus
(q_d = 17 for messages with a digit, q = 29 else).

The shipped firmware is built with paper-90 (cb::kCheckModulus = 0, no check symbol); this test
compiles the same src/timeline.cpp against generated tables of the checked codebook.
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from npulse.protocol import check, codegen, timeline
from npulse.protocol.codebook import load_codebook

from fwsim import ROOT

SRC = ROOT / "firmware" / "arduino" / "npulse_tx" / "src"
YAML = "codebooks/paper-90-checked.yaml"
CB = load_codebook(ROOT / YAML)
Q = CB.link.check_modulus
RULE = check.rule_of(CB)  # per-kind modulus: q_d for messages with a digit, q else

pytestmark = pytest.mark.skipif(shutil.which("g++") is None, reason="g++ not found: native build needs it")


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    d = tmp_path_factory.mktemp("checked_fw")
    (d / "generated").mkdir()
    shutil.copy(SRC / "timeline.h", d / "timeline.h")
    shutil.copy(SRC / "timeline.cpp", d / "timeline.cpp")
    (d / "generated" / codegen.CPP_HEADER).write_text(codegen.cpp_header(CB, YAML))
    (d / "generated" / codegen.CPP_SOURCE).write_text(codegen.cpp_source(CB, YAML))
    exe = d / "check_edges"
    r = subprocess.run(["g++", "-std=c++17", "-O1", "-Wall", "-Werror", "-fsanitize=address,undefined",
                        f"-I{d}", str(d / "timeline.cpp"), str(d / "generated" / codegen.CPP_SOURCE),
                        str(ROOT / "tests" / "firmware" / "tools" / "check_edges.cpp"), "-o", str(exe)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return exe


def run_driver(exe, cases):
    lines = [f"{1 if scheme == 'fixed' else 0} {len(idx)} " + " ".join(map(str, idx)) for scheme, idx in cases]
    r = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return [list(map(int, line.split())) for line in r.stdout.splitlines()]


def python_edges(names, scheme):
    L = CB.link
    parts, s = [], 0
    for _ in range(L.redundancy):
        e, end, _slot = timeline.copy_edges(CB, names, s, scheme)
        parts.append(e)
        s = end + L.G
    return np.concatenate(parts).tolist()


message = st.one_of(
    st.lists(st.sampled_from([s.name for s in CB.symbols if s.kind == "digit"]), min_size=1, max_size=7),
    st.lists(st.sampled_from([s.name for s in CB.symbols if s.kind == "letter"]), min_size=1, max_size=Q - 2),
    st.sampled_from([s.name for s in CB.symbols if s.kind in ("led_id", "message")]).map(lambda n: [n]),
)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.sampled_from(["dynamic", "fixed"]), message), min_size=1, max_size=20))
def test_firmware_check_symbols_equal_python(driver, cases):
    out = run_driver(driver, [(scheme, [CB.index_of[n] for n in names]) for scheme, names in cases])
    assert len(out) == len(cases)
    for (scheme, names), row in zip(cases, out):
        k_fw, edges_fw = row[0], row[1:]
        assert k_fw == RULE.check_count([CB.symbol(n).pulses for n in names])
        assert edges_fw == python_edges(names, scheme), (scheme, names)


def test_checked_firmware_truncates_to_q_minus_2(driver):
    names = ["A"] * (Q + 1)
    (row,) = run_driver(driver, [("dynamic", [CB.index_of[n] for n in names])])
    assert row[0] == 0  # more than q - 2 data symbols: check_pulses refuses; tx_set_led truncates first


def test_checked_firmware_refuses_digit_messages_beyond_qd_minus_2(driver):
    qd = CB.link.check_modulus_digit
    ok = ["5"] * (qd - 2)
    rows = run_driver(driver, [("dynamic", [CB.index_of[n] for n in ok]),
                               ("dynamic", [CB.index_of[n] for n in ok + ["5"]])])
    assert rows[0][0] == RULE.check_count([CB.symbol("5").pulses] * (qd - 2))
    assert rows[1][0] == 0  # a digit message of q_d - 1 symbols: no check symbol (Python raises)


def test_shipped_tables_have_no_check():
    text = (SRC / "generated" / codegen.CPP_HEADER).read_text()
    assert "constexpr uint8_t kCheckModulus = 0;" in text
    assert "constexpr uint8_t kCheckModulusDigit = 0;" in text
