"""``npulse decode FILE --codebook FILE [--json]``: an event file -> decoded messages.

Text: one line per message. ``--json``: one JSON object per line (JSON lines), then a summary
object with ``"summary": true``. Warnings (late or unsorted events, more clusters than P, events out
of view) go to stderr and into the summary.
"""

from __future__ import annotations

import sys
from dataclasses import replace

from npulse.data import resolve
from npulse.host.sources import open_source
from npulse.protocol.auth import read_key_file
from npulse.protocol.codebook import load_codebook

from .ghosts import GhostFilter
from .output import emit_json, ms, warn
from .receiver import Receiver, ReceiverConfig

DETECTORS = ("grid", "dbscan", "pointnet")


def add_receiver_args(p) -> None:
    p.add_argument("--codebook", required=True, metavar="FILE|NAME",
                   help="codebook YAML, or the name of a shipped one (paper-90, hello)")
    p.add_argument("--detector", choices=DETECTORS, default="grid")
    p.add_argument("--scheme", choices=("dynamic", "fixed", "ascii", "optimized"), default="dynamic")
    p.add_argument("--beta", type=float, default=1.0, help="random downsampling factor for detection")
    p.add_argument("--seed", type=int, default=0, help="seed of the downsampling (recorded in the output)")
    p.add_argument("--format", dest="fmt", default=None, help="event file format (default: detect)")
    p.add_argument("--key-file", metavar="FILE", default=None,
                   help="authentication key (one line of 64 hex digits) for a codebook with link.auth; without "
                        "it such messages are 'unauthenticated' (SPEC.md 1, Authentication)")
    p.add_argument("--workers", type=_workers, default=1, metavar="N",
                   help="threads for the receiver (2: the filter of the next step runs beside this step's "
                        "detect..vote, and a file is read ahead; 3+: the filter also in bands of the sensor); "
                        "the messages do not depend on it (default 1)")


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        import argparse

        raise argparse.ArgumentTypeError(f"--workers must be an integer >= 1, not {text!r}")
    return n


def receiver_for(args, meta: dict) -> Receiver:
    cb = load_codebook(resolve("codebook", args.codebook))
    cfg = ReceiverConfig(detector=args.detector, scheme=args.scheme, beta=args.beta, seed=args.seed,
                         leds=cb.link.leds)
    geom = meta.get("geometry")
    if geom:
        cfg = replace(cfg, width=int(geom[0]), height=int(geom[1]))
    key = read_key_file(args.key_file) if getattr(args, "key_file", None) else None
    return Receiver(cb, cfg, key=key, workers=getattr(args, "workers", 1))


def register(sub) -> None:
    p = sub.add_parser("decode", help="decode LED messages from an event source (file, ROS 2 bag, dv://, -)")
    p.add_argument("file", nargs="+", metavar="SOURCE",
                   help="event file, ROS 2 bag, dv://HOST:PORT, metavision:, or - (stdin); several files are "
                        "decoded as a batch (--jobs, --scheduler)")
    p.add_argument("--topic", help="ROS 2 bag topic (event_camera_msgs/EventPacket or dvs_msgs/EventArray)")
    add_receiver_args(p)
    p.add_argument("--json", action="store_true", help="JSON lines, one per message, then a summary")
    p.add_argument("--all", action="store_true", help="print ghosts too (not-ok messages on tracks that have "
                   "carried no ok message: counted in the summary, not printed, by default; host/ghosts.py)")
    p.add_argument("--jobs", type=int, default=1, help="batch: decode files in parallel on a local Dask cluster "
                   "of N worker processes (default 1); the output does not depend on it")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                   help="batch: decode on the Dask scheduler at this address (its workers need npulse and the files)")
    p.set_defaults(func=run)


def decode_file(args, on_message, path=None) -> Receiver:
    with open_source(path or args.file, topic=getattr(args, "topic", None), fmt=args.fmt) as stream:
        rx = receiver_for(args, stream.meta)
        if rx.workers > 1:  # read on a thread, each chunk taken in while the steps before it run
            msgs = rx.decode_chunks(stream)
            try:
                for m in msgs:
                    on_message(m)
            finally:
                msgs.close()  # the reading thread stops before the source closes
        else:
            for chunk in stream:
                for m in rx.feed(chunk):
                    on_message(m)
                del chunk  # not held while the next is read: the reader can reuse its buffer
            for m in rx.flush():
                on_message(m)
        rx.close()
    return rx


def vote_text(m) -> str:
    """How the message was voted, in words: ``3 of 3 copies agree`` (one LED), ``4 of 4 LEDs agree,
    12 copies`` (a mode-1 vote across LEDs: ``agree`` counts LEDs there, ``copies`` all their copies)."""
    if m.kind == "voted":
        n = len(m.tracks)
        return f"{m.agree} of {n} LED{'s' if n != 1 else ''} agree, {m.copies} copies"
    return f"{m.agree} of {m.copies} cop{'ies' if m.copies != 1 else 'y'} agree"


def _decode_one(job):
    """One file of a batch: (messages, receiver stats, warnings, config as run, fingerprint)."""
    args, path = job
    msgs: list = []
    rx = decode_file(args, msgs.append, path)
    return msgs, dict(rx.stats), list(rx.warnings), rx.cfg.to_dict(), rx.cb.fingerprint


def run(args) -> int:
    ghosts = GhostFilter(args.all)

    def show(m) -> None:
        if not ghosts.keep(m):
            return
        if args.json:
            emit_json(m.to_dict())
        else:
            who = f"track {m.track}" if m.kind == "led" else f"tracks {','.join(map(str, m.tracks))} (voted)"
            led = f" LED {m.led_id}" if m.led_id else ""
            print(f"{ms(m.start_us):>12}  {who}{led}  {m.status:<10} {vote_text(m):<30} {m.text}")

    files = args.file
    if len(files) > 1 or args.jobs > 1 or args.scheduler:
        return _run_batch(args, files, show, ghosts)
    args.file = files[0]
    rx = decode_file(args, show)
    for w in rx.warnings:
        warn(w, "decode")
    summary = {"summary": True, "file": args.file, "stats": rx.stats, "warnings": rx.warnings,
               "config": rx.cfg.to_dict(), "seed": args.seed, "fingerprint": rx.cb.fingerprint,
               "ghosts": ghosts.summary(), "workers": rx.workers}
    if args.json:
        emit_json(summary)
    else:
        print(f"{rx.stats['messages']} messages from {rx.stats['events']} events "
              f"({rx.stats['steps']} steps of {ms(rx.cfg.step_us)})")
        if ghosts.text():
            print(ghosts.text())
    return 0


def _run_batch(args, files: list[str], show, ghosts: GhostFilter) -> int:
    """Every file decoded on its own receiver (host/sweep.py: serial, a local Dask cluster, or a
    scheduler); the output is printed in the order of the files, each file's messages then its summary."""
    from .sweep import fmt_eta, run_jobs

    def progress(r, done, total, eta_s):
        print(f"npulse: decoded {done}/{total} files, ETA {fmt_eta(eta_s)}", file=sys.stderr)

    results = run_jobs(_decode_one, [(args, f) for f in files], args.jobs, args.scheduler,
                       progress if len(files) > 1 else None)
    for path, (msgs, stats, warnings, cfg, fingerprint) in zip(files, results):
        if not args.json:
            print(f"== {path}")
        ghosts.reset()  # each file its own tracks
        for m in msgs:
            show(m)
        for w in warnings:
            warn(f"{path}: {w}", "decode")
        if args.json:
            emit_json({"summary": True, "file": path, "stats": stats, "warnings": warnings, "config": cfg,
                       "seed": args.seed, "fingerprint": fingerprint, "ghosts": ghosts.summary(),
                       "workers": getattr(args, "workers", 1)})
        else:
            print(f"{stats['messages']} messages from {stats['events']} events ({stats['steps']} steps)")
            if ghosts.text():
                print(ghosts.text())
    return 0
