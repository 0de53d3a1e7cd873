"""``npulse receive SOURCE --codebook FILE [--mavlink-out URL]``: LED messages -> MAVLink (ground side).

SOURCE is any event source (host/sources: a file, a ROS 2 bag with ``--topic``, ``dv://HOST:PORT``,
``metavision:``, ``-`` for EVT 3.0 on stdin). Decoded telemetry is published as MAVLink 2
(host/ground/publish.py: ATTITUDE, SCALED_IMU, BATTERY_STATUS where the values map,
NAMED_VALUE_FLOAT otherwise, STATUSTEXT for texts), with a HEARTBEAT per second of stream time,
under ``--identity`` (default companion: system 1, component 191). Without ``--mavlink-out`` the
items are printed. ``--realtime`` paces a file at its own event time.

A live source is read into a bounded buffer (``--max-buffer-events``); when the receiver falls
behind the oldest chunks are dropped, counted and reported (host/sources/live.py). Each decoded
ok message's latency is reported: ``latency_us`` = its emission (stream) time minus its last
pulse's event time, ``wall_ms`` = wall time from the arrival of the chunk that completed it to its
emission (live sources). Ctrl-C prints the counters and exits 130.

``--view`` draws the live picture while receiving (host/view, as ``npulse view``): event frames with
the tracked LEDs, their IDs and the last messages, to ``--out DIR`` (PNG frames) or ``--out FILE.mp4``,
or to a window where a display exists (without one and without ``--out``: an error, before anything
is received). The messages published are the same with and without ``--view``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from npulse.host.cmd_decode import add_receiver_args, receiver_for
from npulse.host.sources import DEFAULT_MAX_EVENTS, open_source, source_kind
from npulse.host.output import emit_json, warn

from npulse.host.bridge.signals import stop_on_signals

from .publish import IDENTITIES, SENT_KINDS, GroundPublisher
from .relay import Item, Relay

SLICE_US = 100_000  # events are fed in slices of this much stream time (heartbeats, --realtime pacing)


def register(sub) -> None:
    p = sub.add_parser("receive", help="decode LED messages and re-publish them as MAVLink (ground side)",
                       description=__doc__.split("\n\n", 1)[1] if __doc__ else None)
    p.add_argument("file", metavar="SOURCE", help="event file")
    add_receiver_args(p)
    p.add_argument("--mavlink-out", metavar="URL",
                   help="publish here: udpout:127.0.0.1:14550 (QGC/MAVProxy), tcp:HOST:PORT, tcpin:..., serial")
    p.add_argument("--identity", choices=tuple(IDENTITIES), default="companion",
                   help="companion (default: system 1, component 191) or vehicle (component 1, a quadrotor)")
    p.add_argument("--sysid", type=int, default=None, help="MAVLink system id (default: the identity's, 1)")
    p.add_argument("--compid", type=int, default=None, help="MAVLink component id (default: the identity's)")
    p.add_argument("--mav-type", type=int, default=None, help="HEARTBEAT type (default: the identity's)")
    p.add_argument("--sysid-base", type=int, default=None, metavar="B",
                   help="a message naming drone d goes out as system B + d (default: --sysid - 1, so drone 1 "
                        "is --sysid)")
    p.add_argument("--sysid-map", type=_sysid_map, default=None, metavar="D=S[,D=S...]",
                   help="system id per drone, before --sysid-base (e.g. 1=11,2=12)")
    p.add_argument("--mavlink-version", type=int, choices=(1, 2), default=2)
    p.add_argument("--named-values", choices=("unmapped", "all"), default="unmapped",
                   help="NAMED_VALUE_FLOAT for unmapped values only (default) or for every value too")
    p.add_argument("--topic", help="ROS 2 bag topic")
    p.add_argument("--max-buffer-events", type=int, default=DEFAULT_MAX_EVENTS,
                   help=f"live sources: events buffered before the oldest are dropped (default {DEFAULT_MAX_EVENTS})")
    p.add_argument("--dv-reader", choices=("auto", "npulse", "dv-processing"), default="auto",
                   help="dv:// sources: npulse's own reader for uncompressed streams and dv-processing's for "
                        "compressed ones (auto, default), or always the one named (host/sources/dvnet.py)")
    p.add_argument("--realtime", action="store_true", help="pace the file at its own event time")
    p.add_argument("--json", action="store_true", help="JSON lines: one per published item, then a summary")
    p.add_argument("--quiet", "-q", action="store_true", help="print only the summary")
    v = p.add_argument_group("live picture (--view, as npulse view; host/view)")
    v.add_argument("--view", action="store_true",
                   help="render event frames with the tracks and the last messages while receiving")
    v.add_argument("--out", metavar="DIR|FILE.mp4", default=None,
                   help="with --view: PNG frames into DIR or an MP4 (needed where there is no display)")
    v.add_argument("--frame-us", type=int, default=33_333, help="with --view: event time per frame")
    v.add_argument("--every", type=int, default=1, help="with --view: write every K-th frame")
    v.add_argument("--max-frames", type=int, default=None,
                   help="with --view: stop drawing after N frames written (receiving goes on)")
    v.add_argument("--scale", type=int, default=1, help="with --view: pixel scale of the frames")
    p.set_defaults(func=run)


def _sysid_map(text: str) -> dict[int, int]:
    """``1=11,2=12`` -> {1: 11, 2: 12} (drone ID -> MAVLink system id)."""
    import argparse

    out: dict[int, int] = {}
    for part in text.split(","):
        d, sep, v = part.partition("=")
        if not sep or not d.strip().isdigit() or not v.strip().isdigit():
            raise argparse.ArgumentTypeError(f"expected DRONE=SYSID[,DRONE=SYSID...], got {part!r}")
        out[int(d)] = int(v)
    return out


def _slices(chunk: np.ndarray):
    t = chunk["t"]
    edges = np.arange((int(t[0]) // SLICE_US + 1) * SLICE_US, int(t[-1]) + 1, SLICE_US)
    cuts = np.searchsorted(t, edges, side="left")
    return [p for p in np.split(chunk, cuts) if p.size]


def summary_text(s: dict) -> str:
    """The summary in words; its last line is ``summary: 5 values, 1 text from 24 decoded messages
    (3 not ok, not published) -> udpout:127.0.0.1:14550 (sysid 1): 5 NAMED_VALUE_FLOAT, 1 STATUSTEXT,
    9 HEARTBEAT, 0 send errors`` (only the kinds sent are named); the live counters and the latency,
    where there are any, come on lines before it."""
    n_msgs = int(s["receiver"].get("messages", 0)) if s["receiver"] else 0
    line = (f"summary: {s['values']} value{'s' if s['values'] != 1 else ''}, {s['texts']} text"
            f"{'s' if s['texts'] != 1 else ''} from {n_msgs} decoded message{'s' if n_msgs != 1 else ''}")
    not_ok = sum(v for k, v in s["relay"].items() if k.startswith("not_ok_"))
    if not_ok:
        line += f" ({not_ok} not ok, not published)"
    if s["mavlink"] is not None:
        m = s["mavlink"]
        sent = ", ".join(f"{m[k]} {k.upper()}" for k in SENT_KINDS if m.get(k))
        drones = m.get("drone_sysids") or {}
        who = f"sysid {s['sysid']}" + "".join(f", drone {d}: sysid {v}" for d, v in drones.items())
        line += (f" -> {s['mavlink_out']} ({who}): {sent or 'nothing but'}"
                 f"{', ' if sent else ' '}{m['heartbeats']} HEARTBEAT, {m['send_errors']} send errors")
        if m.get("unmapped_drone"):
            line += f", {m['unmapped_drone']} not published (drone's sysid outside 1..255)"
    if s["interrupted"]:
        line += "; interrupted"
    pre = []
    lv = s.get("live")
    if lv:
        pre.append(f"live: {lv['received_events']} events received, {lv['dropped_events']} dropped "
                   f"({lv['dropped_chunks']} chunks, drop-oldest), at most {lv['max_buffered_events']} buffered")
    la = s.get("latency") or {}
    if la.get("n"):
        pre.append(f"latency: median {la['median_us']} us of event time over {la['n']} messages"
                   + (f", median {la['median_wall_ms']} ms wall" if la.get("median_wall_ms") is not None else ""))
    return "\n".join(pre + [line])



def run(args) -> int:
    with stop_on_signals():
        return _run(args)


def _run(args) -> int:
    sink = None
    if getattr(args, "view", False):
        from npulse.host.view.cli import FrameSink

        sink = FrameSink(args.out, args.frame_us, args.every, args.max_frames)  # before any MAVLink goes out
    elif getattr(args, "out", None) is not None:
        from npulse.host.view.cli import ViewError

        raise ViewError("--out is for --view frames: add --view")
    pub = GroundPublisher(args.mavlink_out, args.identity, args.sysid, args.compid, args.mav_type,
                          args.mavlink_version, args.named_values, sysid_base=getattr(args, "sysid_base", None),
                          sysid_map=getattr(args, "sysid_map", None)) if args.mavlink_out else None
    items: list[Item] = []
    latencies: list[dict] = []
    status = 0

    def show(it: Item, lat: dict | None = None) -> None:
        items.append(it)
        if pub is not None:
            pub.publish(it)
        if args.quiet:
            return
        if args.json:
            emit_json({**it.to_dict(), **(lat or {})})
        else:
            print(f"{it.start_us / 1e6:10.3f} s  {it.source:<6} {it.describe()}", flush=True)

    def latency(m, stream) -> dict | None:
        if m.status != "ok":
            return None
        d = {"latency_us": int(m.t_us - m.end_us)}
        at = getattr(stream, "arrival_at", None)  # the chunk that brought the stream to the emission
        arrival = at(m.t_us) if at is not None else getattr(stream, "last_arrival", None)
        if arrival is not None:
            d["wall_ms"] = round((time.monotonic() - arrival) * 1e3, 3)
        latencies.append(d)
        return d

    rx = relay = stream = view = None
    wall0 = t0 = None
    warm = None
    try:
        if source_kind(args.file) in ("dv", "stdin", "metavision"):  # live: pay imports and JIT before it streams
            from npulse.host.sources.warmup import warm_up

            warm = warm_up(lambda meta: receiver_for(args, meta))
        with open_source(args.file, topic=args.topic, fmt=args.fmt, max_events=args.max_buffer_events,
                         dv_reader=getattr(args, "dv_reader", "auto")) as stream:
            rx = receiver_for(args, stream.meta)
            relay = Relay(rx.cb)
            if sink is not None:
                from npulse.host.view.render import FrameRenderer

                geo = stream.meta.get("geometry") or [rx.cfg.width, rx.cfg.height]
                view = FrameRenderer(rx, geo[0], geo[1], args.frame_us, scale=args.scale)

            def feed(part):
                """The receiver's messages for ``part``, drawn on the frames with --view (until full)."""
                nonlocal view
                if view is None:
                    return rx.feed(part)
                done = sink.write(view.feed(part))
                msgs = view.take_messages()
                if done:
                    view = None  # enough frames: receive on without drawing
                return msgs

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
                    for m in feed(part):
                        lat = latency(m, stream)
                        for it in relay.feed(m):
                            show(it, lat)
                    for it in relay.advance(int(part["t"][-1])):
                        show(it)
                    if pub is not None:
                        pub.stream_time(int(part["t"][-1]))
            if view is not None:
                sink.write(view.flush())
                final = view.take_messages()
            else:
                final = rx.flush()
            for m in final:
                lat = latency(m, stream)
                for it in relay.feed(m):
                    show(it, lat)
            for it in relay.flush():
                show(it)
    except KeyboardInterrupt:
        status = 130
        print("npulse receive: interrupted", file=sys.stderr)
    finally:
        if pub is not None:
            pub.close()
        if sink is not None:
            sink.close()
    if rx is not None:
        for w in rx.warnings:
            warn(w, "receive")
    summary = {"summary": True, "file": args.file, "published": len(items),
               "values": sum(i.kind == "value" for i in items), "texts": sum(i.kind == "text" for i in items),
               "relay": dict(relay.stats) if relay else {}, "receiver": rx.stats if rx else {},
               "mavlink_out": args.mavlink_out, "mavlink": pub.summary() if pub else None,
               "sysid": pub.ident["sysid"] if pub else args.sysid, "interrupted": status == 130,
               "live": (stream.meta.get("live") if stream is not None else None),
               "dv_reader": (stream.meta.get("dv_reader") if stream is not None else None),
               "latency": _latency_summary(latencies)}
    if warm is not None:
        summary["warm_up"] = warm
    if sink is not None:
        summary["view"] = {"out": args.out, "frames": len(sink.written), "frame_us": args.frame_us}
    if args.json:
        emit_json(summary)
    else:
        if sink is not None:
            print(f"view: {len(sink.written)} frames -> {args.out or 'window'}")
        print(summary_text(summary))
    return status


def _latency_summary(lat: list[dict]) -> dict:
    if not lat:
        return {"n": 0}
    ev = np.array([d["latency_us"] for d in lat])
    out = {"n": len(lat), "median_us": int(np.median(ev)), "max_us": int(ev.max())}
    wall = [d["wall_ms"] for d in lat if "wall_ms" in d]
    out["median_wall_ms"] = round(float(np.median(wall)), 3) if wall else None
    out["max_wall_ms"] = round(float(max(wall)), 3) if wall else None
    return out
