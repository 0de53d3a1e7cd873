"""Honest receiver output (issue 18): the decode text's vote wording, ``receive``'s summary in words,
``Message.text``, ``Receiver.feed`` with the Metavision (x, y, p, t) and tonic (t, x, y, p) layouts,
the demo's warnings line, fig7 with the paper's numbers."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from _bridgehelpers import CB, REAL_TLOG, render_events, run_cli
from npulse.host.events.open import write_events
from npulse.protocol.timeline import read_edges_csv


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rx")
    rc, so, se = run_cli(["bridge", "--mavlink", REAL_TLOG, "--fast", "--duration", "6", "--mode", "1",
                          "--sim", tmp, "-q"])
    assert rc == 0, se
    ev = render_events(read_edges_csv(tmp / "timeline.csv", CB.link.leds), seed=3)
    path = tmp / "events.npy"
    write_events(path, ev)
    return ev, path


def _messages(events, chunk=200_000):
    from npulse.host.receiver import Receiver

    rx = Receiver(CB)
    out = []
    for i in range(0, len(events), chunk):
        out += rx.feed(events[i:i + chunk])
    return [m.to_dict() for m in out + rx.flush()]


def test_feed_takes_metavision_and_tonic_layouts(scene):
    ev, _ = scene
    want = _messages(ev)
    assert any(m["status"] == "ok" for m in want)
    mv = np.empty(len(ev), dtype=[("x", "<u2"), ("y", "<u2"), ("p", "<i2"), ("t", "<i8")])
    tonic = np.empty(len(ev), dtype=[("t", "<i8"), ("x", "<i2"), ("y", "<i2"), ("p", "<i1")])
    for a in (mv, tonic):
        for k in "xytp":
            a[k] = ev[k]
    tonic["p"] = np.where(ev["p"] > 0, 1, -1)  # tonic's -1/+1 polarity
    assert _messages(mv) == want
    assert _messages(tonic) == want


def test_feed_rejects_an_array_without_the_fields():
    from npulse.host.receiver import Receiver
    from npulse.host.receiver.receiver import ReceiverError

    with pytest.raises(ReceiverError, match="fields x, y, t, p"):
        Receiver(CB).feed(np.zeros(3, dtype=[("a", "<i4")]))


def test_message_text_is_the_json_text(scene):
    from npulse.host.receiver import Receiver

    ev, _ = scene
    rx = Receiver(CB)
    msgs = rx.feed(ev) + rx.flush()
    assert msgs and all(m.text == m.to_dict()["text"] for m in msgs)
    assert any(m.text.startswith("attitude") for m in msgs if m.status == "ok")


def test_decode_text_says_what_agreed(scene, tmp_path):
    import subprocess
    import sys

    _, path = scene
    proc = subprocess.run([sys.executable, "-m", "npulse", "decode", path, "--codebook", "paper-90"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    lines = [l for l in proc.stdout.splitlines() if " ms " in l and "track" in l]
    voted = [l for l in lines if "(voted)" in l]
    single = [l for l in lines if "(voted)" not in l]
    assert voted and single
    assert all(re.search(r"\b4 of 4 LEDs agree, 12 copies\b", l) for l in voted if " ok " in l), voted
    assert all(re.search(r"\b\d of \d cop(y|ies) agree\b", l) for l in single), single
    assert not any(re.search(r"\b\d+/\d+\b", l) for l in lines)


def test_receive_summary_in_words(scene):
    _, path = scene
    rc, so, se = run_cli(["receive", path, "--codebook", "paper-90"])
    assert rc == 0, se
    last = so.strip().splitlines()[-1]
    assert last.startswith("summary: ") and "{" not in last and "decoded message" in last


def test_receive_summary_names_the_mavlink_counts():
    from npulse.host.ground.cli import summary_text

    s = {"values": 2, "texts": 1, "receiver": {"messages": 9}, "relay": {"not_ok_invalid": 3},
         "mavlink": {"heartbeats": 4, "named_value_float": 2, "statustext": 1, "send_errors": 0},
         "mavlink_out": "udpout:127.0.0.1:1", "sysid": 42, "interrupted": False}
    assert summary_text(s) == ("summary: 2 values, 1 text from 9 decoded messages (3 not ok, not published) -> "
                               "udpout:127.0.0.1:1 (sysid 42): 2 NAMED_VALUE_FLOAT, 1 STATUSTEXT, 4 HEARTBEAT, "
                               "0 send errors")


def test_demo_warnings_line_says_what():
    from npulse.host.demo import _warnings_line

    assert _warnings_line([]) == "receiver warnings: none"
    assert _warnings_line(["more LED candidates than P = 4"]) == \
        "receiver warnings (1): more LED candidates than P = 4"


def test_fig7_shows_the_papers_numbers_and_redraws_from_csv(tmp_path):
    import subprocess
    import sys

    from npulse.host.cmd_figures import paper_fig7_bins

    bins = paper_fig7_bins()
    assert [(lo, hi) for lo, hi, _, _ in bins] == [(2.0, 6.0), (6.0, 9.0), (9.0, 12.0), (12.0, 15.0)]
    assert bins[3][2] == (87.32, 2.88) and bins[2][3] is None
    csv = tmp_path / "f7.csv"
    csv.write_text("distance_m,SAR,SAR_std,MAR,MAR_std\n2,100,0,100,0\n14,90,1,95,2\n")
    png = tmp_path / "f7.png"
    proc = subprocess.run([sys.executable, "-m", "npulse", "figures", "fig7", "-o", png, "--data", csv],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert png.stat().st_size > 20_000
    csv.write_text("distance_m,SAR\n")
    proc = subprocess.run([sys.executable, "-m", "npulse", "figures", "fig7", "-o", png, "--data", csv],
                          capture_output=True, text=True)
    assert proc.returncode == 1 and f"{csv}:1: expected the header" in proc.stderr


def test_fig4_axes_name_their_units(tmp_path, monkeypatch):
    """The full-range panel is in seconds with plain ticks (no "1e6" offset over a ms axis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from npulse.host.cli import build_parser

    figs = []
    monkeypatch.setattr(plt, "close", lambda fig=None: figs.append(fig))
    args = build_parser().parse_args(["figures", "fig4", "-o", str(tmp_path / "f4.png")])
    assert args.func(args) == 0
    (fig,) = figs
    fig.canvas.draw()
    left, right = fig.axes
    assert left.get_ylabel() == "total transmission time (s)" and right.get_ylabel() == "total transmission time (ms)"
    assert left.yaxis.get_offset_text().get_text() == "" and right.yaxis.get_offset_text().get_text() == ""
    top = max(line.get_ydata().max() for line in left.get_lines())
    assert top == pytest.approx(2000.0)  # fixed N-pulse, N = 1000: N^2 t_p = 2000 s
    plt.close(fig)


def test_receiver_and_config_are_documented():
    from npulse.host.receiver import Receiver, ReceiverConfig

    assert "feed(events)" in Receiver.__doc__ and "Metavision" in Receiver.__doc__
    assert "Times in µs" in ReceiverConfig.__doc__


def test_demo_report_without_matplotlib_skips_the_plots(tmp_path, monkeypatch, capsys):
    import sys
    from types import SimpleNamespace

    from npulse.host.demo import _report

    monkeypatch.setitem(sys.modules, "matplotlib", None)
    args = SimpleNamespace(seed=1, altitude=20.0, mavlink_out="udpout:127.0.0.1:1")
    sc = SimpleNamespace(sar=100.0, mar=100.0, messages_ok=1, messages_sent=1)
    rows = [{"t_s": 0.0, "name": "ATT_ROLL", "original": -0.0376, "expected": -0.0376, "decoded": -0.0376}]
    _report(tmp_path, args, "model", sc, rows, {"duration_us": 3_000_000}, [], 10, 1, 1, ["a warning"])
    md = (tmp_path / "report.md").read_text()
    assert "ATT_ROLL" in md and "receiver warnings (1): a warning" in md and "values.png" not in md
    err = capsys.readouterr().err
    assert "npulse demo: warning: plots skipped" in err and "pip install 'npulse[plots]'" in err
