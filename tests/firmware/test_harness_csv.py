"""The simavr harness's edge CSV, read by npulse.host.fwemu (no toolchain needed)."""

from __future__ import annotations

import numpy as np
import pytest

from npulse.host.fwemu import FirmwareEmulatorError, read_harness_edges

HEADER = "led,t_us,level,cycle\n"


def test_edges_per_led_in_us_from_cycles(tmp_path):
    p = tmp_path / "edges.csv"
    p.write_text(HEADER + "0,1,1,16\n2,2,1,40\n0,3,0,56\n")
    per = read_harness_edges(p, leds=4)
    assert [e.tolist() for e in per] == [[1.0, 3.5], [], [2.5], []]
    assert all(e.dtype == np.float64 for e in per)


@pytest.mark.parametrize("text, where", [
    ("led,t,level\n0,1,1\n", ":1: unexpected header"),
    (HEADER + "0,1,1,16\n0,2,1,32\n", ":3: LED 0 edges do not alternate"),
    (HEADER + "1,1,0,16\n", ":2: LED 1 edges do not alternate"),
])
def test_bad_csv_names_the_line(tmp_path, text, where):
    p = tmp_path / "edges.csv"
    p.write_text(text)
    with pytest.raises(FirmwareEmulatorError, match=where):
        read_harness_edges(p)
