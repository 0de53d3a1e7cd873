from pathlib import Path

import numpy as np
import pytest

from npulse.host.pose.errors import LayoutError, PoseError
from npulse.host.pose.layout import check_codebook, load_layout, parse_layout
from npulse.host.sim.scene import kite_leds, panel_leds
from npulse.protocol.generated import Paper90Codec

ROOT = Path(__file__).resolve().parents[2]
KITE = ROOT / "codebooks" / "layouts" / "uav-kite.yaml"
PANEL = ROOT / "codebooks" / "layouts" / "lab-panel.yaml"


def test_committed_layouts_match_the_simulator_geometry():
    kite = load_layout(KITE)
    assert kite.ids == (1, 2, 3, 4) and kite.coplanar
    # the simulator hangs the kite 15 cm under the body centre (engine.World.__init__)
    np.testing.assert_allclose(kite.points, kite_leds() + np.array([0.0, 0.0, 0.15]), atol=1e-9)
    panel = load_layout(PANEL)
    np.testing.assert_allclose(panel.points, panel_leds(), atol=1e-12)
    cb = Paper90Codec.codebook()
    check_codebook(kite, cb)
    check_codebook(panel, cb)


GOOD = "leds:\n  1: [0, 0, 0]\n  2: [0.1, 0, 0]\n  3: [0, 0.1, 0]\n"


@pytest.mark.parametrize("text, line, words", [
    ("leds:\n  1: [0, 0, 0]\n  2: [0.1, 0, 0]\n  3: [0, 0.1, 0]\ncolour: red\n", 5, "unknown key"),
    ("leds:\n  1: [0, 0, 0]\n  x: [0.1, 0, 0]\n  3: [0, 0.1, 0]\n", 3, "not an integer"),
    ("leds:\n  1: [0, 0, 0]\n  0: [0.1, 0, 0]\n  3: [0, 0.1, 0]\n", 3, "not an integer >= 1"),
    ("leds:\n  1: [0, 0, 0]\n  2: [0.1, 0]\n  3: [0, 0.1, 0]\n", 3, "three finite numbers"),
    ("leds:\n  1: [0, 0, 0]\n  2: [0.1, .nan, 0]\n  3: [0, 0.1, 0]\n", 3, "three finite numbers"),
    ("leds:\n  1: [0, 0, 0]\n  2: [0.1, 0, 0]\n  3: [0.0001, 0, 0]\n", 4, "closer than 1 mm"),
    ("leds:\n  1: [0, 0, 0]\n  2: [0.1, 0, 0]\n", 2, "at least 3 LEDs"),
    ("leds:\n  1: [0, 0, 0]\n  2: [0.1, 0, 0]\n  3: [0.2, 0, 0]\n  4: [0.3, 0, 0]\n", 2, "one line"),
    ("leds:\n  1: [0, 0, 0]\n  1: [0.1, 0, 0]\n  3: [0, 0.1, 0]\n", 3, "duplicate key"),
    ("units: cm\n" + GOOD, 1, "metres"),
    ("leds: [1, 2, 3]\n", 1, "map LED ids"),
    ("layout: x\n", 1, "no 'leds'"),
    ("leds:\n  1: [0, 0, 0\n", None, "YAML syntax"),
])
def test_bad_layouts_name_file_and_line(text, line, words):
    with pytest.raises(LayoutError) as ei:
        parse_layout(text, "lay.yaml")
    assert words in str(ei.value)
    if line is not None:
        assert ei.value.line == line
        assert str(ei.value).startswith(f"lay.yaml:{line}: ")


def test_good_small_layout_and_non_coplanar():
    lay = parse_layout(GOOD, "g.yaml")
    assert lay.ids == (1, 2, 3) and lay.coplanar and lay.name == "g"
    lay4 = parse_layout(GOOD + "  4: [0, 0, 0.1]\n", "g4.yaml")
    assert not lay4.coplanar


def test_layout_must_match_the_codebook_led_count():
    cb = Paper90Codec.codebook()
    with pytest.raises(PoseError, match="has 3 LEDs.*P = 4.*missing: 4"):
        check_codebook(parse_layout(GOOD, "three.yaml"), cb)
    five = GOOD + "  4: [0.1, 0.1, 0]\n  5: [0.2, 0.1, 0]\n"
    with pytest.raises(PoseError, match="not in the codebook: 5"):
        check_codebook(parse_layout(five, "five.yaml"), cb)


def test_unreadable_layout_file(tmp_path):
    with pytest.raises(LayoutError, match="cannot read"):
        load_layout(tmp_path / "missing.yaml")
