"""``npulse view``: headless PNG / MP4 frames of a simulated recording with the tracked LEDs and messages."""

from __future__ import annotations

import json

import numpy as np
import pytest

from _livehelpers import PAPER90_YAML, make_scene, npulse
from _bridgehelpers import POSITIONS


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("view")
    return tmp, make_scene(tmp)


def test_view_png_frames_show_tracks_and_messages(scene):
    import cv2

    tmp, (sent, ev, path) = scene
    out = tmp / "frames"
    rc, so, se = npulse(["view", path, "--codebook", PAPER90_YAML, "--out", out, "--every", "25", "--json"])
    assert rc == 0, se
    s = json.loads(so)
    files = sorted(out.glob("frame_*.png"))
    span = int(ev["t"][-1]) // 33_333 + 1
    assert s["rendered"] == span and len(files) == s["frames"] == -(-span // 25)
    last = cv2.imread(str(files[-1]))
    assert last.shape == (720, 1280, 3)  # a .npy states no geometry: the receiver's default 1280 x 720
    green = (last[:, :, 1] > 200) & (last[:, :, 0] < 50) & (last[:, :, 2] < 50)
    for x, y in POSITIONS:  # a locked track's circle around every LED
        assert green[y - 20:y + 20, x - 20:x + 20].sum() > 10, (x, y)
    text = (last[:, :, 2] > 200) & (last[:, :, 1] > 150) & (last[:, :, 0] < 50)  # message lines (amber)
    assert text[-80:, :400].sum() > 50 and s["messages"] >= 10
    first = cv2.imread(str(files[0]))
    ffirst = (first[:, :, 2] > 200) & (first[:, :, 1] > 150) & (first[:, :, 0] < 50)
    assert ffirst[-80:, :400].sum() == 0


def test_view_mp4_and_max_frames(scene):
    import cv2

    tmp, (sent, ev, path) = scene
    mp4 = tmp / "v.mp4"
    rc, so, se = npulse(["view", path, "--codebook", PAPER90_YAML, "--out", mp4, "--max-frames", "12", "--json"])
    assert rc == 0, se
    assert json.loads(so)["frames"] == 12
    cap = cv2.VideoCapture(str(mp4))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    assert n == 12
