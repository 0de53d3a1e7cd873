"""Quiet output (issue 12 item 3): ghosts — not-ok messages on tracks that have carried no ok
message — are counted in the summary, not printed, unless ``--all``."""

from __future__ import annotations

import json
from pathlib import Path

from npulse.host.ghosts import GhostFilter
from npulse.host.receiver.receiver import Message
from npulse.protocol.messages import Content

from test_cli import npulse

SPARKLERS = Path(__file__).parent / "data" / "events" / "prophesee_sparklers_evt2.raw"


def _m(track, status, tracks=None, kind="led"):
    return Message(0, 0, 1, track, tuple(tracks or (track,)), None, ("A",), Content("text", text="A"), status, 1, 1,
                   kind=kind)


def test_ghosts_are_counted_not_kept():
    g = GhostFilter()
    assert not g.keep(_m(1, "invalid"))
    assert not g.keep(_m(2, "incomplete"))
    assert g.keep(_m(3, "ok"))
    assert g.keep(_m(3, "invalid"))  # its track carried an ok message: printed as before
    assert g.keep(_m(None, "incomplete", tracks=(5, 3), kind="voted"))  # a vote with an ok track
    assert not g.keep(_m(None, "incomplete", tracks=(5, 6), kind="voted"))
    assert g.keep(_m(1, "ok"))  # track 1's earlier ghost is reported as "later ok"
    s = g.summary()
    assert s == {"ghosts": 3, "by_status": {"incomplete": 2, "invalid": 1}, "on_tracks_later_ok": 1, "printed": False}
    assert g.text().startswith("3 ghosts not printed (2 incomplete, 1 invalid")


def test_all_keeps_ghosts_and_still_counts_them():
    g = GhostFilter(show_all=True)
    assert g.keep(_m(1, "invalid")) and g.summary()["ghosts"] == 1 and g.summary()["printed"]
    g.reset()
    assert g.summary()["ghosts"] == 0 and GhostFilter().text() == ""


def test_decode_hides_ghosts_by_default_and_all_prints_them():
    """On the real sparklers recording (no LED in it) most messages are ghosts."""
    def run(*extra):
        lines = [json.loads(x) for x in npulse("decode", SPARKLERS, "--codebook", "paper-90", "--json", *extra)
                 .stdout.splitlines()]
        return lines[:-1], lines[-1]

    quiet, qsum = run()
    loud, lsum = run("--all")
    assert qsum["ghosts"]["ghosts"] == lsum["ghosts"]["ghosts"] > 0
    assert len(loud) == lsum["stats"]["messages"] == len(quiet) + qsum["ghosts"]["ghosts"]
    ok_tracks = {m["track"] for m in quiet if m["status"] == "ok"}
    assert all(m["status"] == "ok" or m["track"] in ok_tracks for m in quiet)
    hidden = [m for m in loud if m not in quiet]
    assert {m["status"] for m in hidden} <= set(qsum["ghosts"]["by_status"])
    text = npulse("decode", SPARKLERS, "--codebook", "paper-90").stdout
    assert f"{qsum['ghosts']['ghosts']} ghosts not printed" in text and "--all prints them" in text
