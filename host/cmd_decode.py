"""``npulse decode FILE --codebook FILE [--json]``: an event file -> decoded messages.

Text: one line per message. ``--json``: one JSON object per line (JSON lines), then a summary
object with ``"summary": true``. Warnings (late or unsorted events, more clusters than P, events out
of view) go to stderr and into the summary.
"""

from __future__ import annotations

import sys
from dataclasses import replace

from npulse.host.sources import open_source
from npulse.protocol.codebook import load_codebook

from .output import emit_json, ms
from .receiver import Receiver, ReceiverConfig

DETECTORS = ("grid", "dbscan", "pointnet")


def add_receiver_args(p) -> None:
    p.add_argument("--codebook", required=True, metavar="FILE")
    p.add_argument("--detector", choices=DETECTORS, default="grid")
    p.add_argument("--scheme", choices=("dynamic", "fixed", "ascii", "optimized"), default="dynamic")
    p.add_argument("--beta", type=float, default=1.0, help="random downsampling factor for detection")
    p.add_argument("--seed", type=int, default=0, help="seed of the downsampling (recorded in the output)")
    p.add_argument("--format", dest="fmt", default=None, help="event file format (default: detect)")


def receiver_for(args, meta: dict) -> Receiver:
    cb = load_codebook(args.codebook)
    cfg = ReceiverConfig(detector=args.detector, scheme=args.scheme, beta=args.beta, seed=args.seed,
                         leds=cb.link.leds)
    geom = meta.get("geometry")
    if geom:
        cfg = replace(cfg, width=int(geom[0]), height=int(geom[1]))
    return Receiver(cb, cfg)


def register(sub) -> None:
    p = sub.add_parser("decode", help="decode LED messages from an event source (file, ROS 2 bag, dv://, -)")
    p.add_argument("file", metavar="SOURCE", help="event file, ROS 2 bag, dv://HOST:PORT, metavision:, or - (stdin)")
    p.add_argument("--topic", help="ROS 2 bag topic (event_camera_msgs/EventPacket or dvs_msgs/EventArray)")
    add_receiver_args(p)
    p.add_argument("--json", action="store_true", help="JSON lines, one per message, then a summary")
    p.set_defaults(func=run)


def decode_file(args, on_message) -> Receiver:
    with open_source(args.file, topic=getattr(args, "topic", None), fmt=args.fmt) as stream:
        rx = receiver_for(args, stream.meta)
        for chunk in stream:
            for m in rx.feed(chunk):
                on_message(m)
        for m in rx.flush():
            on_message(m)
    return rx


def run(args) -> int:
    def show(m) -> None:
        if args.json:
            emit_json(m.to_dict())
        else:
            who = f"track {m.track}" if m.kind == "led" else f"tracks {','.join(map(str, m.tracks))} (voted)"
            led = f" LED {m.led_id}" if m.led_id else ""
            print(f"{ms(m.start_us):>12}  {who}{led}  {m.status:<10} {m.agree}/{m.copies}  {m.content.describe()}")

    rx = decode_file(args, show)
    for w in rx.warnings:
        print(f"npulse: warning: {w}", file=sys.stderr)
    summary = {"summary": True, "file": args.file, "stats": rx.stats, "warnings": rx.warnings,
               "config": rx.cfg.to_dict(), "seed": args.seed, "fingerprint": rx.cb.fingerprint}
    if args.json:
        emit_json(summary)
    else:
        print(f"{rx.stats['messages']} messages from {rx.stats['events']} events "
              f"({rx.stats['steps']} steps of {ms(rx.cfg.step_us)})")
    return 0
