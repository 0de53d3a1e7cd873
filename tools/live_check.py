"""Live from ``dv://`` end to end, in one go (issue 16's number): serve a recording with
``npulse replay FILE --to dv://127.0.0.1:PORT --realtime --json``, wait for its ``listening on``
line (no fixed sleeps), receive it with ``npulse receive dv://127.0.0.1:PORT --codebook CB --json``,
and print one JSON line: sent / received / decoded / dropped events and chunks (``lost_before_buffer``:
sent but never received, lost inside dv-processing's reader), published items, latency
(event time and wall), each process's wall and CPU seconds (CPU-s per stream second), the load
average before and after, and, with ``--reference``, the file path's items and speed
(``npulse receive FILE ...``) and whether the live run published the same items.

Usage (from the repository root, with the venv's npulse)::

    python tools/live_check.py [--raw uav2.raw] [--reference] [--receive-arg=--max-buffer-events=...]

``--replay-arg=--preload`` builds the sender's packets before it listens (npulse's own dv writer
then costs ~0.06 CPU-s per stream second, ~0.5 without it, on this 2-core machine; dv-processing's
``NetworkWriter``, ``--replay-arg=--writer=dv-processing``, ~0.3 and ~1.5);
``--receive-arg=--dv-reader=dv-processing`` reads with dv-processing's ``NetworkReader`` instead of
npulse's; ``--receive-arg=--workers=2`` runs the receiver's filter on a second thread. The receiver's
``stream_cpu_s`` counts its process from the first chunk to the stream's end (no start-up).
Without ``--raw`` (or when it does not exist) the recording is simulated first:
``npulse simulate uav-mode2 --seed 1 --duration 9 -o RAW`` (not timed).
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path


def _npulse() -> list[str]:
    return [sys.executable, "-m", "npulse.host.cli"]


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _wait(p: subprocess.Popen) -> dict:
    """Wait for ``p``; its exit status, CPU seconds (user + sys, its threads) and max RSS."""
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    return {"rc": p.returncode, "cpu_s": round(ru.ru_utime + ru.ru_stime, 2), "user_s": round(ru.ru_utime, 2),
            "max_rss_mb": round(ru.ru_maxrss / 1024, 1)}


def _items(lines: list[dict]) -> list[dict]:
    return [{k: v for k, v in d.items() if k not in ("latency_us", "wall_ms")} for d in lines]


def _key(d: dict) -> str:
    return json.dumps(d, sort_keys=True)


def _json_lines(text: str) -> list[dict]:
    return [json.loads(x) for x in text.splitlines() if x.startswith("{")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--raw", default="uav2.raw", help="recording (simulated when missing)")
    ap.add_argument("--scenario", default="uav-mode2")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=9.0)
    ap.add_argument("--codebook", default="codebooks/paper-90.yaml")
    ap.add_argument("--port", type=int, default=None, help="default: a free TCP port")
    ap.add_argument("--receive-arg", action="append", default=[], help="extra argument for npulse receive")
    ap.add_argument("--replay-arg", action="append", default=[], help="extra argument for npulse replay")
    ap.add_argument("--reference", action="store_true", help="also receive the file (same items? its speed)")
    ap.add_argument("--keep", metavar="DIR", help="write the live and reference JSON lines here")
    a = ap.parse_args(argv)

    raw = Path(a.raw)
    if not raw.exists():
        print(f"simulating {a.scenario} seed {a.seed}, {a.duration:g} s -> {raw}", file=sys.stderr)
        subprocess.run(_npulse() + ["simulate", a.scenario, "--seed", str(a.seed), "--duration", str(a.duration),
                                    "-o", str(raw)], check=True, stdout=subprocess.DEVNULL)
    port = a.port or _free_port()
    url = f"dv://127.0.0.1:{port}"
    load0 = os.getloadavg()
    rp = subprocess.Popen(_npulse() + ["replay", str(raw), "--to", url, "--realtime", "--json", *a.replay_arg],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = rp.stdout.readline()
    if not line.startswith("listening on"):
        rp.kill()
        print(f"replay did not start: {line!r} {rp.stderr.read()}", file=sys.stderr)
        return 1
    w0 = time.monotonic()
    rx = subprocess.Popen(_npulse() + ["receive", url, "--codebook", a.codebook, "--json", *a.receive_arg],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    import threading

    got: dict = {}

    def drain(name, f):
        got[name] = f.read()

    threads = [threading.Thread(target=drain, args=(n, f)) for n, f in
               (("rx_out", rx.stdout), ("rx_err", rx.stderr), ("rp_out", rp.stdout), ("rp_err", rp.stderr))]
    for t in threads:
        t.start()
    rx_use = _wait(rx)
    rx_wall = time.monotonic() - w0
    rp_use = _wait(rp)
    for t in threads:
        t.join()
    load1 = os.getloadavg()
    lines = _json_lines(got["rx_out"])
    if rx_use["rc"] != 0 or not lines or not lines[-1].get("summary"):
        print(f"receive failed (rc {rx_use['rc']}): {got['rx_err'][-2000:]}", file=sys.stderr)
        return 1
    s, items = lines[-1], lines[:-1]
    rsum = next((d for d in _json_lines(got["rp_out"]) if d.get("summary")), {})
    span = rsum.get("span_s") or a.duration
    lv = s.get("live") or {}
    res = {
        "raw": str(raw), "url": url, "load_before": [round(x, 2) for x in load0],
        "load_after": [round(x, 2) for x in load1],
        "received_events": lv.get("received_events"), "received_chunks": lv.get("received_chunks"),
        "decoded_events": s["receiver"].get("events"), "dropped_events": lv.get("dropped_events"),
        "dropped_chunks": lv.get("dropped_chunks"), "max_buffered_events": lv.get("max_buffered_events"),
        "sent_events": rsum.get("events"),
        # dv-processing's own reader queue drops packets silently when its reader thread is starved:
        # those never reach npulse's buffer (its counters cannot see them); the sender's count can
        "lost_before_buffer": (rsum.get("events") or 0) - (lv.get("received_events") or 0),
        "counts_exact": lv.get("received_events") == (s["receiver"].get("events") or 0) + (lv.get("dropped_events") or 0),
        "published": s.get("published"), "values": s.get("values"), "texts": s.get("texts"),
        "messages": s["receiver"].get("messages"), "latency": s.get("latency"),
        "receiver": {"wall_s": round(rx_wall, 2), **rx_use, "cpu_s_per_stream_s": round(rx_use["cpu_s"] / span, 3),
                     # from the first chunk to the end of the stream (no imports, warm-up, connecting)
                     "stream_cpu_s": lv.get("stream_cpu_s"), "warm_up": s.get("warm_up"),
                     "stream_cpu_s_per_stream_s": (round(lv["stream_cpu_s"] / span, 3) if lv.get("stream_cpu_s")
                                                   else None),
                     "dv_reader": s.get("dv_reader")},
        "replay": {**{k: rsum.get(k) for k in ("events", "batches", "late_batches", "max_late_ms", "wall_s", "drained",
                                                 "finished", "send_cpu_s", "preloaded", "writer", "compression")},
                   **rp_use,
                   "send_cpu_s_per_stream_s": round(rsum["send_cpu_s"] / span, 3) if rsum.get("send_cpu_s") else None},
    }
    if rp_use["rc"] != 0:
        res["replay"]["stderr"] = got["rp_err"][-500:]
    if a.reference:
        before = os.times()
        w1 = time.monotonic()
        ref = subprocess.run(_npulse() + ["receive", str(raw), "--codebook", a.codebook, "--json"],
                             capture_output=True, text=True)
        after = os.times()
        ref_lines = _json_lines(ref.stdout)
        rs = ref_lines[-1] if ref_lines else {}
        cpu = (after.children_user - before.children_user) + (after.children_system - before.children_system)
        n_ev = (rs.get("receiver") or {}).get("events") or 0
        ref_items = sorted(_key(d) for d in _items(ref_lines[:-1]))
        live_items = sorted(_key(d) for d in _items(items))
        res["reference"] = {"rc": ref.returncode, "published": rs.get("published"), "events": n_ev,
                            "wall_s": round(time.monotonic() - w1, 2), "cpu_s": round(cpu, 2),
                            "mev_per_cpu_s": round(n_ev / cpu / 1e6, 2) if cpu else None,
                            "latency": rs.get("latency"), "load_after": [round(x, 2) for x in os.getloadavg()]}
        res["same_items_as_file"] = ref_items == live_items
        if a.keep:
            Path(a.keep).mkdir(parents=True, exist_ok=True)
            Path(a.keep, "reference.jsonl").write_text(ref.stdout)
    if a.keep:
        Path(a.keep).mkdir(parents=True, exist_ok=True)
        Path(a.keep, "live.jsonl").write_text(got["rx_out"])
    print(json.dumps(res), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
