"""``npulse receive SOURCE --view``: the live picture while receiving (PNG frames / MP4, headless),
with the same items published as without it."""

from __future__ import annotations

import json

import pytest

from _livehelpers import PAPER90_YAML, decode_json, make_scene, npulse
from _bridgehelpers import POSITIONS


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rview")
    sent, ev, path = make_scene(tmp)
    items, summary = decode_json(["receive", path, "--codebook", PAPER90_YAML, "--json"])
    return tmp, ev, path, items


def test_receive_view_png_frames_and_the_same_items(scene):
    import cv2

    tmp, ev, path, want = scene
    out = tmp / "frames"
    items, s = decode_json(["receive", path, "--codebook", PAPER90_YAML, "--json", "--view", "--out", out,
                            "--every", "25"])
    assert items == want and want  # drawing changes nothing that is published
    files = sorted(out.glob("frame_*.png"))
    span = int(ev["t"][-1]) // 33_333 - int(ev["t"][0]) // 33_333 + 1
    assert s["view"]["frames"] == len(files) == -(-span // 25)
    last = cv2.imread(str(files[-1]))
    assert last.shape == (720, 1280, 3)
    green = (last[:, :, 1] > 200) & (last[:, :, 0] < 50) & (last[:, :, 2] < 50)
    for x, y in POSITIONS:  # a locked track's circle around every LED
        assert green[y - 20:y + 20, x - 20:x + 20].sum() > 10, (x, y)
    amber = (last[:, :, 2] > 200) & (last[:, :, 1] > 150) & (last[:, :, 0] < 50)
    assert amber[-80:, :400].sum() > 50  # the last messages' lines


def test_receive_view_mp4_stops_drawing_at_max_frames(scene):
    import cv2

    tmp, ev, path, want = scene
    mp4 = tmp / "live.mp4"
    items, s = decode_json(["receive", path, "--codebook", PAPER90_YAML, "--json", "--view", "--out", mp4,
                            "--max-frames", "5"])
    assert items == want and s["view"]["frames"] == 5  # receiving went on after the 5th frame
    cap = cv2.VideoCapture(str(mp4))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    assert n == 5


def test_receive_view_headless_without_out_is_a_clear_error(scene, monkeypatch):
    tmp, ev, path, _ = scene
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    rc, so, se = npulse(["receive", path, "--codebook", PAPER90_YAML, "--view"])
    assert rc != 0 and "--out" in se and "no display" in se and so == ""
    rc, so, se = npulse(["receive", path, "--codebook", PAPER90_YAML, "--out", tmp / "x"])
    assert rc != 0 and "--view" in se
