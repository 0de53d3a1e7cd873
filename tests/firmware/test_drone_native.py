"""The firmware's transmitter-ID header (issue 13): built natively with the tables of
codebooks/paper-90-drones.yaml, LedEdgeGen sends the header (drone ID pulses) before the message and
the check over both, edge-exact against the Python timeline, for random messages and drone IDs (both
the dynamic and the fixed scheme); set_drone_id refuses IDs outside 1..D.

The shipped firmware is built with paper-90 (cb::kDroneIds = 0, no header); this test compiles the
same src/timeline.cpp against generated tables of the drone-ID codebook.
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
YAML = "codebooks/paper-90-drones.yaml"
CB = load_codebook(ROOT / YAML)
Q, D = CB.link.check_modulus, CB.link.drone_ids

pytestmark = pytest.mark.skipif(shutil.which("g++") is None, reason="g++ not found: native build needs it")


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    d = tmp_path_factory.mktemp("drone_fw")
    (d / "generated").mkdir()
    shutil.copy(SRC / "timeline.h", d / "timeline.h")
    shutil.copy(SRC / "timeline.cpp", d / "timeline.cpp")
    (d / "generated" / codegen.CPP_HEADER).write_text(codegen.cpp_header(CB, YAML))
    (d / "generated" / codegen.CPP_SOURCE).write_text(codegen.cpp_source(CB, YAML))
    exe = d / "drone_edges"
    r = subprocess.run(["g++", "-std=c++17", "-O1", "-Wall", "-Wextra", "-Werror", "-fsanitize=address,undefined",
                        f"-I{d}", str(d / "timeline.cpp"), str(d / "generated" / codegen.CPP_SOURCE),
                        str(ROOT / "tests" / "firmware" / "tools" / "drone_edges.cpp"), "-o", str(exe)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return exe


def run_driver(exe, cases):
    lines = [f"{1 if scheme == 'fixed' else 0} {drone} {len(idx)} " + " ".join(map(str, idx))
             for scheme, drone, idx in cases]
    r = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return [list(map(int, line.split())) for line in r.stdout.splitlines()]


def python_edges(names, scheme, drone):
    L = CB.link
    parts, s = [], 0
    for _ in range(L.redundancy):
        e, end, _slot = timeline.copy_edges(CB, names, s, scheme, drone)
        parts.append(e)
        s = end + L.G
    return np.concatenate(parts).tolist()


message = st.one_of(
    st.lists(st.sampled_from([s.name for s in CB.symbols if s.kind == "digit"]), min_size=1, max_size=7),
    st.lists(st.sampled_from([s.name for s in CB.symbols if s.kind == "letter"]), min_size=1, max_size=Q - 3),
    st.sampled_from([s.name for s in CB.symbols if s.kind in ("led_id", "message")]).map(lambda n: [n]),
)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.sampled_from(["dynamic", "fixed"]), st.integers(1, D), message), min_size=1, max_size=20))
def test_firmware_header_and_check_equal_python(driver, cases):
    out = run_driver(driver, [(scheme, drone, [CB.index_of[n] for n in names]) for scheme, drone, names in cases])
    assert len(out) == len(cases)
    for (scheme, drone, names), row in zip(cases, out):
        accepted, k_fw, edges_fw = row[0], row[1], row[2:]
        assert accepted == 1
        assert k_fw == check.check_count([drone] + [CB.symbol(n).pulses for n in names], Q)
        assert edges_fw == python_edges(names, scheme, drone), (scheme, drone, names)


def test_firmware_refuses_drone_ids_outside_1_to_D(driver):
    idx = [CB.index_of["LOW_BATTERY"]]
    rows = run_driver(driver, [("dynamic", 3, idx), ("dynamic", 0, idx), ("dynamic", D + 1, idx)])
    assert [r[0] for r in rows] == [1, 0, 0]
    # a refused ID keeps the previous one (3): the header still has 3 pulses
    for r in rows:
        assert r[2:] == python_edges(["LOW_BATTERY"], "dynamic", 3)


def test_checked_firmware_with_header_truncates_to_q_minus_3(driver):
    names = ["A"] * (Q + 1)
    (row,) = run_driver(driver, [("dynamic", 1, [CB.index_of[n] for n in names])])
    # tx_set_led truncates to q - 3 message symbols; LedEdgeGen given more refuses the check (0)
    assert row[1] == 0


def test_shipped_tables_have_no_drone_id():
    text = (SRC / "generated" / codegen.CPP_HEADER).read_text()
    assert "constexpr uint8_t kDroneIds = 0;" in text
