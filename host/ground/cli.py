"""``npulse receive SOURCE --codebook FILE [--mavlink-out URL]``: LED messages -> MAVLink (ground side).

SOURCE is an event file (any format ``npulse decode`` reads). Decoded telemetry is published as
NAMED_VALUE_FLOAT (values: GYRO_X, ATT_ROLL, BATT_VOLT, ...) and STATUSTEXT (predefined and
spelled messages), with a HEARTBEAT per second of stream time, under ``--sysid`` (default 42),
component MAV_COMP_ID_ONBOARD_COMPUTER, so QGroundControl / MAVProxy show it. Without
``--mavlink-out`` the items are printed. ``--realtime`` paces the file at its own event time.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from npulse.host.cmd_decode import add_receiver_args, receiver_for
from npulse.host.events.open import iter_events
from npulse.host.output import emit_json, warn

from npulse.host.bridge.signals import stop_on_signals

from .mavout import DEFAULT_SYSID, MAV_COMP_ID_ONBOARD_COMPUTER, MavlinkPublisher
from .relay import Item, Relay

SLICE_US = 100_000  # events are fed in slices of this much stream time (heartbeats, --realtime pacing)


def register(sub) -> None:
    p = sub.add_parser("receive", help="decode LED messages and re-publish them as MAVLink (ground side)",
                       description=__doc__.split("\n\n", 1)[1] if __doc__ else None)
    p.add_argument("file", metavar="SOURCE", help="event file")
    add_receiver_args(p)
    p.add_argument("--mavlink-out", metavar="URL",
                   help="publish here: udpout:127.0.0.1:14550 (QGC/MAVProxy), tcp:HOST:PORT, tcpin:..., serial")
    p.add_argument("--sysid", type=int, default=DEFAULT_SYSID, help=f"MAVLink system id (default {DEFAULT_SYSID})")
    p.add_argument("--compid", type=int, default=MAV_COMP_ID_ONBOARD_COMPUTER,
                   help=f"MAVLink component id (default {MAV_COMP_ID_ONBOARD_COMPUTER}, onboard computer)")
    p.add_argument("--realtime", action="store_true", help="pace the file at its own event time")
    p.add_argument("--json", action="store_true", help="JSON lines: one per published item, then a summary")
    p.add_argument("--quiet", "-q", action="store_true", help="print only the summary")
    p.set_defaults(func=run)


def _slices(chunk: np.ndarray):
    t = chunk["t"]
    edges = np.arange((int(t[0]) // SLICE_US + 1) * SLICE_US, int(t[-1]) + 1, SLICE_US)
    cuts = np.searchsorted(t, edges, side="left")
    return [p for p in np.split(chunk, cuts) if p.size]


def summary_text(s: dict) -> str:
    """The summary in words: ``summary: 5 values, 1 text from 24 decoded messages (3 not ok skipped)
    -> udpout:127.0.0.1:14550 (sysid 42): 5 NAMED_VALUE_FLOAT, 1 STATUSTEXT, 9 HEARTBEAT, 0 send errors``."""
    n_msgs = int(s["receiver"].get("messages", 0)) if s["receiver"] else 0
    line = (f"summary: {s['values']} value{'s' if s['values'] != 1 else ''}, {s['texts']} text"
            f"{'s' if s['texts'] != 1 else ''} from {n_msgs} decoded message{'s' if n_msgs != 1 else ''}")
    not_ok = sum(v for k, v in s["relay"].items() if k.startswith("not_ok_"))
    if not_ok:
        line += f" ({not_ok} not ok, not published)"
    if s["mavlink"] is not None:
        m = s["mavlink"]
        line += (f" -> {s['mavlink_out']} (sysid {s['sysid']}): {m['named_value_float']} NAMED_VALUE_FLOAT, "
                 f"{m['statustext']} STATUSTEXT, {m['heartbeats']} HEARTBEAT, {m['send_errors']} send errors")
    if s["interrupted"]:
        line += "; interrupted"
    return line


def run(args) -> int:
    with stop_on_signals():
        return _run(args)


def _run(args) -> int:
    pub = MavlinkPublisher(args.mavlink_out, args.sysid, args.compid) if args.mavlink_out else None
    items: list[Item] = []
    status = 0

    def show(it: Item) -> None:
        items.append(it)
        if pub is not None:
            pub.publish(it)
        if args.quiet:
            return
        if args.json:
            emit_json(it.to_dict())
        else:
            print(f"{it.start_us / 1e6:10.3f} s  {it.source:<6} {it.describe()}", flush=True)

    rx = relay = None
    wall0 = t0 = None
    try:
        with iter_events(args.file, fmt=args.fmt) as stream:
            rx = receiver_for(args, stream.meta)
            relay = Relay(rx.cb)
            for chunk in stream:
                if not chunk.size:
                    continue
                for part in _slices(chunk):
                    t_first = int(part["t"][0])
                    if args.realtime:
                        if wall0 is None:
                            wall0, t0 = time.monotonic(), t_first
                        wait = wall0 + (t_first - t0) / 1e6 - time.monotonic()
                        if wait > 0:
                            time.sleep(wait)
                    for m in rx.feed(part):
                        for it in relay.feed(m):
                            show(it)
                    for it in relay.advance(int(part["t"][-1])):
                        show(it)
                    if pub is not None:
                        pub.stream_time(int(part["t"][-1]))
            for m in rx.flush():
                for it in relay.feed(m):
                    show(it)
            for it in relay.flush():
                show(it)
    except KeyboardInterrupt:
        status = 130
        print("npulse receive: interrupted", file=sys.stderr)
    finally:
        if pub is not None:
            pub.close()
    if rx is not None:
        for w in rx.warnings:
            warn(w, "receive")
    summary = {"summary": True, "file": args.file, "published": len(items),
               "values": sum(i.kind == "value" for i in items), "texts": sum(i.kind == "text" for i in items),
               "relay": dict(relay.stats) if relay else {}, "receiver": rx.stats if rx else {},
               "mavlink_out": args.mavlink_out, "mavlink": pub.stats if pub else None,
               "sysid": args.sysid, "interrupted": status == 130}
    if args.json:
        emit_json(summary)
    else:
        print(summary_text(summary))
    return status
