"""Helpers of the live-source tests: a simulated mode-1 recording (bridge --sim -> rendered events)."""

from __future__ import annotations

import contextlib
import io
import json
import socket
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
for p in (HERE.parent, HERE.parent / "bridge"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from _bridgehelpers import CB, PAPER90_YAML, REAL_TLOG, free_udp_port, render_events  # noqa: E402


def npulse(argv) -> tuple[int, str, str]:
    """Run the real ``npulse`` CLI in-process: (exit code, stdout, stderr)."""
    from npulse.host.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in argv])
    return rc, out.getvalue(), err.getvalue()


def make_scene(tmp: Path, mode: int = 1, duration: str = "9", extra=("--low-battery-v", "16.3"), seed: int = 3):
    """(sent ground truth, events array, path of an .npy recording) of a simulated bridge run."""
    from npulse.host.events.open import write_events
    from npulse.protocol.timeline import read_edges_csv

    rc, so, se = npulse(["bridge", "--mavlink", REAL_TLOG, "--fast", "--duration", duration, "--mode", str(mode),
                         "--sim", tmp, "-q", *extra])
    assert rc == 0, se
    sent = json.loads((tmp / "sent.json").read_text())
    ev = render_events(read_edges_csv(tmp / "timeline.csv", CB.link.leds), seed=seed)
    path = tmp / "events.npy"
    write_events(path, ev)
    return sent, ev, path


def free_tcp_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def decode_json(argv) -> tuple[list[dict], dict]:
    rc, so, se = npulse(argv)
    assert rc == 0, se
    lines = [json.loads(x) for x in so.splitlines()]
    return lines[:-1], lines[-1]


__all__ = ["CB", "PAPER90_YAML", "npulse", "make_scene", "free_tcp_port", "free_udp_port", "decode_json"]
