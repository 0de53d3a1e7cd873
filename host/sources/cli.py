"""``npulse export FILE -o BAG --topic T`` (event file -> ROS 2 bag) and
``npulse replay SOURCE --to dv://HOST:PORT [--realtime]`` (serve a recording as a live dv stream).

replay prints ``listening on dv://HOST:PORT`` (stdout, flushed) once the server is up, waits for
``--clients`` receivers (default 1; ``--clients-timeout`` seconds, an error when none came), then
sends and waits until its queue is drained, then closes (the receivers see the end of the stream).

dv-processing 2.1's ``NetworkWriter`` destructor deadlocks while a client is connected (it holds
the GIL while its I/O thread waits for it), so replay never destroys it: after its summary it
flushes its output and ends the process with ``os._exit``. Before that it waits until every byte
was acknowledged by the receivers and shuts the connections down for writing (``DvServer.finish``;
``finished`` in the summary), so the last packet is not cut off; the receivers see the end of the
stream at the FIN.

``--writer npulse`` (default) serves the stream with npulse's own server (host/sources/dvnet.py:
the AEDAT 4.0 network framing written by numpy, read by dv-processing's ``NetworkReader`` as by
npulse's); ``--writer dv-processing`` uses dv-processing's ``NetworkWriter`` (``--compression``
LZ4/ZSTD to try a compressed stream as a DV server may send it).

``--preload`` builds every packet before ``listening on`` (not timed; about 16 bytes per event), so
the paced sends cost only the writer's work (``send_cpu_s`` in the summary: the process's CPU
seconds, all threads, from the first client to the end), as a camera costs its host nothing.
"""

from __future__ import annotations

import os
import sys
import time

from npulse.host.output import emit_json, prefix

from . import open_source
from .errors import SourceError


def register(sub) -> None:
    p = sub.add_parser("export", help="write an event file to a ROS 2 bag (event_camera_msgs or dvs_msgs)",
                       description=__doc__)
    p.add_argument("file", metavar="SOURCE")
    p.add_argument("-o", "--output", required=True, metavar="BAG", help="new bag folder")
    p.add_argument("--topic", required=True)
    p.add_argument("--encoding", choices=("evt3", "evt2", "dvs"), default="evt3",
                   help="EventPacket evt3/evt2 payload, or dvs_msgs/EventArray (default evt3)")
    p.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    p.add_argument("--packet-us", type=int, default=1000, help="event time per message (default 1000 µs)")
    p.add_argument("--format", dest="fmt", default=None, help="input event file format (default: detect)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run_export)

    r = sub.add_parser("replay", help="serve a recording as a live dv-processing network stream",
                       description=__doc__)
    r.add_argument("file", metavar="SOURCE")
    r.add_argument("--to", required=True, metavar="dv://HOST:PORT")
    r.add_argument("--realtime", action="store_true", help="pace the events at their own time")
    r.add_argument("--speed", type=float, default=1.0, metavar="F",
                   help="with --realtime: pace at F times the events' own time (default 1). Without "
                        "--realtime packets go out as fast as they are built, in bursts that can overrun a "
                        "dv-processing reader's queue (it drops silently)")
    r.add_argument("--batch-us", type=int, default=1000, help="event time per packet (default 1000 µs)")
    r.add_argument("--preload", action="store_true",
                   help="build every packet before listening (about 16 bytes of memory per event), so the "
                        "paced sends cost only the writer's work, as a camera's would not cost the host")
    r.add_argument("--writer", choices=("npulse", "dv-processing"), default="npulse",
                   help="the stream's server: npulse's own (numpy framing, one sendall per packet, TCP "
                        "backpressure instead of drops; default) or dv-processing's NetworkWriter")
    r.add_argument("--compression", choices=("NONE", "LZ4", "LZ4_HIGH", "ZSTD", "ZSTD_HIGH"), default="NONE",
                   help="packet compression, with --writer dv-processing (default NONE: on loopback "
                        "compressing costs the sender and the reader CPU and saves nothing)")
    r.add_argument("--clients", type=int, default=1, help="receivers to wait for before sending (default 1)")
    r.add_argument("--clients-timeout", type=float, default=30.0, metavar="S")
    r.add_argument("--topic", help="ROS 2 bag topic, when SOURCE is a bag")
    r.add_argument("--format", dest="fmt", default=None)
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=run_replay)


def _geometry(args, topic: str | None = None) -> tuple[int, int]:
    with open_source(args.file, topic=topic, fmt=args.fmt) as s:
        if s.meta.get("geometry"):
            return tuple(s.meta["geometry"])
        mx = my = -1
        for c in s:
            mx, my = max(mx, int(c["x"].max())), max(my, int(c["y"].max()))
    if mx < 0:
        raise SourceError(f"{args.file}: no events")
    return mx + 1, my + 1


def run_export(args) -> int:
    from .rosbag import write_bag

    geo = _geometry(args)
    with open_source(args.file, fmt=args.fmt) as s:
        counts = write_bag(args.output, s, args.topic, geo, encoding=args.encoding, storage=args.storage,
                           packet_us=args.packet_us)
    counts.update({"summary": True, "file": args.file, "bag": args.output, "geometry": list(geo)})
    if args.json:
        emit_json(counts)
    else:
        print(f"{counts['events']} events in {counts['messages']} {counts['msgtype']} messages "
              f"({args.encoding}) on {args.topic} -> {args.output}")
    return 0


def run_replay(args) -> int:
    from .dv import open_server, preload_stores, serve_events

    if args.compression != "NONE" and args.writer != "dv-processing":
        raise SourceError(f"--compression {args.compression}: npulse's dv writer sends uncompressed packets; "
                          "use --writer dv-processing")
    geo = _geometry(args, args.topic)
    server = open_server(args.to, geo, args.writer, args.compression)
    pre = None
    if args.preload:
        with open_source(args.file, topic=args.topic, fmt=args.fmt) as s:
            pre = preload_stores(s, geo, args.batch_us, server.packer())
    try:
        print(f"listening on {args.to}", flush=True)
        end = time.monotonic() + args.clients_timeout
        while server.clients() < args.clients:
            if time.monotonic() > end:
                raise SourceError(f"{args.to}: {server.clients()} of {args.clients} receivers connected "
                                  f"within {args.clients_timeout:g} s")
            time.sleep(0.01)
        wall0, cpu0 = time.monotonic(), time.process_time()
        with open_source(args.file, topic=args.topic, fmt=args.fmt) as s:
            counts = serve_events(server, s, batch_us=args.batch_us, realtime=args.realtime, speed=args.speed,
                                  preloaded=pre)
        drained = server.drain()
        finished = server.finish() if drained else False
        counts.update({"summary": True, "file": args.file, "to": args.to, "realtime": args.realtime,
                       "writer": args.writer, "compression": args.compression,
                       "speed": args.speed if args.realtime else None,
                       "wall_s": round(time.monotonic() - wall0, 3), "drained": drained, "finished": finished,
                       "send_cpu_s": round(time.process_time() - cpu0, 3)})
    except BaseException:
        _exit_now(1 if not isinstance(sys.exc_info()[1], KeyboardInterrupt) else 130, sys.exc_info()[1])
    if args.json:
        emit_json(counts)
    else:
        print(f"sent {counts['events']} events in {counts['batches']} packets to {args.to} "
              f"in {counts['wall_s']} s ({counts['late_batches']} packets late)", file=sys.stderr)
    _exit_now(0)
    return 0  # pragma: no cover


def _exit_now(code: int, exc: BaseException | None = None) -> None:
    """End the process without destroying the NetworkWriter (see the module docstring)."""
    if isinstance(exc, KeyboardInterrupt):
        print(f"{prefix('replay')}: interrupted", file=sys.stderr)
    elif exc is not None:
        print(f"{prefix('replay')}: error: {exc}", file=sys.stderr)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
