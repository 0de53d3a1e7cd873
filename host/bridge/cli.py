"""``npulse bridge``: MAVLink telemetry -> npulse LED messages (the air side).

    npulse bridge --mavlink URL [--fields F ...] [--mode {1,2}] [--period S] [--fast]
                  (--serial PORT | --sim OUT)

Every ``--period`` seconds (default 3 s, the paper's online scheme) the latest value of the next
selected field (mode 1) or sensor (mode 2) is sent; "Low battery" and "Telemetry link lost" go
out as predefined messages when they happen (see ``schedule.py`` for the exact rules).
``--serial`` drives a transmitter over the host link (``link.py``: ACKs, retries, reconnect, a
bounded queue); ``--sim`` writes the LED timeline and a JSON of what was sent (``simout.py``).
Ctrl-C stops cleanly: the counters are printed (and the ``--sim`` files written), exit code 130.
Once the source is open ``npulse bridge: ready: reading URL`` goes to stderr (wait for it, not a time).
"""

from __future__ import annotations

import json
import math
import sys
import time

from npulse.data import resolve
from npulse.protocol.codebook import load_codebook
from npulse.protocol.generated import Paper90Codec

from .encode import command_for
from .errors import BridgeError
from .fields import channel_label, parse_fields, sensors_of
from .link import PRIO_EVENT, PRIO_VALUE, LinkSender
from .schedule import EventConfig, Scheduler, Tick
from .signals import stop_on_signals
from .source import MavlinkSource


def register(sub) -> None:
    p = sub.add_parser("bridge", help="send MAVLink telemetry as LED messages (air side)",
                       description=__doc__.split("\n\n", 2)[2] if __doc__ else None)
    p.add_argument("--mavlink", required=True, metavar="URL",
                   help="pymavlink connection string: udpin:0.0.0.0:14550, udpout:HOST:PORT, tcp:HOST:PORT, "
                        "/dev/ttyACM0:57600, or a log file: MAVLink .tlog, ArduPilot dataflash .BIN, PX4 ULog "
                        ".ulg (replayed in real time; --fast: at once)")
    p.add_argument("--mavlink-source", default="0", metavar="SYS[:COMP]",
                   help="take values only from this system (and component; 0: any autopilot component of "
                        "it); default 0: the first vehicle whose heartbeat arrives (firmware rule, "
                        "firmware/README.md 'MAVLink input'); others are counted as filtered")
    p.add_argument("--mavlink-baud", type=int, default=None, metavar="BAUD", help="baud of a serial MAVLink device")
    p.add_argument("--fields", nargs="+", metavar="F",
                   help="what to send: sensors (attitude gyro accel mag battery altitude), SENSOR.CHANNEL "
                        "(battery.voltage, altitude.relative, attitude.roll), MESSAGE or MESSAGE.field "
                        "(RAW_IMU.xgyro); default: attitude gyro accel mag battery.voltage battery.remaining "
                        "altitude.relative")
    p.add_argument("--mode", type=int, choices=(1, 2), default=1,
                   help="1: one field per message on all LEDs; 2: a 3-axis sensor per message (default 1)")
    p.add_argument("--period", type=float, default=3.0, metavar="S", help="seconds between messages (default 3)")
    p.add_argument("--fast", action="store_true", help="replay a .tlog as fast as possible (stream time kept)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after S seconds of stream time")
    p.add_argument("--codebook", metavar="FILE|NAME", help="codebook YAML or a shipped name (paper-90, hello; default: paper-90)")
    p.add_argument("--scheme", choices=("dynamic", "fixed", "ascii"), default="dynamic")
    p.add_argument("--low-battery-v", type=float, default=None, metavar="V",
                   help="send 'Low battery' below this voltage (default: off)")
    p.add_argument("--low-battery-pct", type=float, default=20.0, metavar="PCT",
                   help="send 'Low battery' below this remaining charge (default 20; negative: off)")
    p.add_argument("--link-timeout", type=float, default=3.0, metavar="S",
                   help="send 'Telemetry link lost' after S seconds without a vehicle HEARTBEAT (default 3; 0: off)")
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument("--serial", metavar="PORT", help="transmitter's serial port (host link, SPEC.md Sect. 6)")
    out.add_argument("--sim", metavar="OUT", help="write OUT/timeline.csv and OUT/sent.json instead")
    p.add_argument("--baud", type=int, default=115200, help="host-link baud (default 115200)")
    p.add_argument("--ack-timeout", type=float, default=0.5, metavar="S", help="host-link ACK timeout (default 0.5)")
    p.add_argument("--retries", type=int, default=3, help="resends after an ACK timeout (default 3)")
    p.add_argument("--queue", type=int, default=8, metavar="N",
                   help="commands held while the transmitter is busy or gone (default 8; oldest value dropped)")
    p.add_argument("--settle", type=float, default=2.0, metavar="S",
                   help="after opening the port wait S seconds before sending (an Arduino resets on open; default 2)")
    p.add_argument("--drain", type=float, default=10.0, metavar="S",
                   help="at the end, wait up to S seconds for queued commands (default 10)")
    p.add_argument("--json", action="store_true", help="JSON lines: one per message sent, then the summary")
    p.add_argument("--quiet", "-q", action="store_true", help="print only the summary")
    p.add_argument("--no-request", action="store_true",
                   help="live sources: do not send a GCS heartbeat and stream requests (bridge/requests.py)")
    p.add_argument("--request-rate", type=float, default=10.0, metavar="HZ",
                   help="rate asked for with SET_MESSAGE_INTERVAL / REQUEST_DATA_STREAM (default 10 Hz)")
    p.set_defaults(func=run)


def _warn(text: str) -> None:
    print(f"npulse bridge: warning: {text}", file=sys.stderr, flush=True)


class _Printer:
    def __init__(self, args, cb):
        self.cb = cb
        self.json = args.json
        self.quiet = args.quiet

    def planned(self, p, t0: float | None) -> None:
        if self.quiet:
            return
        rel = p.time_s - (t0 or p.time_s)
        if self.json:
            d = {"slot": p.slot, "time_s": p.time_s, "t_s": round(rel, 3), "kind": p.kind, "sensor": p.sensor,
                 "text": p.text, "event": p.event,
                 "values": [{"axis": v.axis, "value": v.value, "msg": v.msg} for v in p.values]}
            print(json.dumps(d), flush=True)
        else:
            print(f"{rel:9.2f} s  slot {p.slot:<5} {p.kind:<10} {describe(self.cb, p)}", flush=True)


def parse_source(text: str) -> tuple[int, int]:
    """``SYS[:COMP]`` of ``--mavlink-source`` as (sysid, compid), each 0..255; 0 = automatic."""
    sys_s, _, comp_s = str(text).partition(":")
    try:
        sysid, compid = int(sys_s), int(comp_s or 0)
    except ValueError:
        raise BridgeError(f"--mavlink-source must be SYS or SYS:COMP (integers), got {text!r}") from None
    if not (0 <= sysid <= 255 and 0 <= compid <= 255) or (compid and not sysid):
        raise BridgeError(f"--mavlink-source {text!r}: sysid and compid are 0..255, a compid needs a sysid")
    return sysid, compid


def run(args) -> int:
    with stop_on_signals():
        return _run(args)


def _run(args) -> int:
    cb = load_codebook(resolve("codebook", args.codebook)) if args.codebook else Paper90Codec.codebook()
    if not (args.period > 0 and math.isfinite(args.period)):
        raise BridgeError(f"--period must be > 0, got {args.period}")
    if args.queue < 1 or args.retries < 0:
        raise BridgeError("--queue must be >= 1 and --retries >= 0")
    channels = parse_fields(cb, args.fields)
    events = EventConfig(low_battery_v=args.low_battery_v,
                         low_battery_pct=args.low_battery_pct if args.low_battery_pct >= 0 else None,
                         link_timeout_s=args.link_timeout if args.link_timeout > 0 else None)
    sched = Scheduler(channels, args.mode, args.period, events)
    source = MavlinkSource.open(args.mavlink, fast=args.fast, baud=args.mavlink_baud,
                                source=parse_source(args.mavlink_source))
    requester = None
    if not source.replay and not getattr(args, "no_request", False):
        from .requests import StreamRequester, needed_messages

        requester = StreamRequester(source.conn, needed_messages(channels), rate_hz=args.request_rate)
    printer = _Printer(args, cb)
    sender = None
    if args.serial:
        sender = LinkSender(args.serial, cb, mode=args.mode, scheme=args.scheme, period_s=args.period,
                            baud=args.baud, queue_max=args.queue, ack_timeout_s=args.ack_timeout,
                            retries=args.retries, busy_retries=max(4, int(math.ceil(2 * args.period / 0.25))),
                            settle_s=max(0.0, args.settle), on_warning=_warn)
    planned = []
    what = (f"{len(channels)} fields" if args.mode == 1 else f"{len(sensors_of(channels))} sensors")
    status = 0
    t_start = None
    # readiness line (stderr, every mode): the source is open and Ctrl-C now stops cleanly; a test or a
    # supervisor waits for it instead of sleeping
    try:
        if not args.quiet and not args.json:  # inside the try: a Ctrl-C right after it still gives 130
            print(f"npulse bridge: {args.mavlink} -> {args.serial or args.sim} ({cb.name} {cb.fingerprint}, mode "
                  f"{args.mode}, {what}, every {args.period:g} s, {args.scheme})", flush=True)
        print(f"npulse bridge: ready: reading {args.mavlink}", file=sys.stderr, flush=True)
        while True:
            if requester is not None:
                requester.pump()
            inputs = source.poll(timeout=0.02)
            if not source.replay:
                inputs.append(Tick(time.time()))
            stop = False
            for x in inputs:
                if t_start is None:
                    t_start = x.time_s
                if args.duration is not None and x.time_s - t_start > args.duration:
                    stop = True
                    break
                for p in sched.push(x):
                    planned.append(p)
                    printer.planned(p, sched.t0)
                    if sender is not None:
                        _submit(sender, cb, p)
                        _backpressure(sender, args)
            if sender is not None:
                sender.pump()
            if stop or source.eof:
                break
        if sender is not None:
            if not sender.drain(args.drain):
                _warn(f"{sender.summary()['queued']} commands still queued after --drain {args.drain:g} s")
    except KeyboardInterrupt:
        status = 130
        print("npulse bridge: interrupted", file=sys.stderr)
    finally:
        source.close()
        if sender is not None:
            sender.close()
    if source.replay and source.stats["readings"] == 0 and status != 130:
        kind = source.stats.get("kind", "MAVLink telemetry")
        _warn(f"{args.mavlink}: the {kind} log yielded no field the bridge maps "
              f"({source.stats['messages']} messages read; see host/telemetry.py, host/bridge/autopilot.py)")
        if source.stats.get("filtered") and source.stats.get("locked") is None:
            _warn(f"{args.mavlink}: {source.stats['filtered']} messages with values came before any vehicle "
                  "heartbeat and were filtered; name their source with --mavlink-source SYS:COMP")
    summary = {"summary": True, "source": args.mavlink, "mavlink": dict(source.stats),
               "mavlink_receive_errors": source.receive_errors, "schedule": sched.stats.to_dict(),
               "sent": len(planned), "interrupted": status == 130}
    if requester is not None:
        summary["requests"] = requester.summary()
    if args.sim:
        from .simout import write_sim

        meta = {"mode": args.mode, "period_s": args.period, "source": args.mavlink, "counters": summary}
        csv_path, json_path, tl = write_sim(args.sim, cb, planned, args.scheme, meta)
        summary["sim"] = {"timeline": str(csv_path), "sent": str(json_path), "transmissions": len(tl.transmissions),
                          "edges": int(sum(len(e) for e in tl.edges))}
    if sender is not None:
        summary["link"] = sender.summary()
    _print_summary(summary, args.json)
    return status


def describe(cb, p) -> str:
    """``attitude.roll = -0.0294 (ATTITUDE)``, ``"Low battery" (low_battery)``."""
    if p.kind == "predefined":
        return p.describe()
    vals = ", ".join(f"{channel_label(cb, v.sensor, v.axis)} = {v.value:.6g}" for v in p.values)
    return f"{vals} ({'/'.join(dict.fromkeys(v.msg for v in p.values))})"


def _submit(sender: LinkSender, cb, p) -> None:
    kind, fields = command_for(cb, p)
    sender.submit(kind, fields, describe(cb, p), PRIO_EVENT if p.kind == "predefined" else PRIO_VALUE, p)


def _backpressure(sender: LinkSender, args) -> None:
    """With --fast, wait for room in the queue while the transmitter is connected (a replay must not
    outrun the link); when the port is gone the drop policy applies instead."""
    if not args.fast:
        return
    while sender.full and sender.connected:
        sender.pump()
        time.sleep(0.002)


def _print_summary(s: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(s), flush=True)
        return
    m, sc = s["mavlink"], s["schedule"]
    print(f"summary: mavlink {m['messages']} messages, {m['bad']} bad frames skipped "
          f"({s['mavlink_receive_errors']} receive errors), {m['readings']} readings, {m['heartbeats']} vehicle "
          f"heartbeats; {sc['slots']} slots: {s['sent']} sent ({sc['events']} events), {sc['slots_empty']} empty, "
          f"{sc['slots_missed']} missed{'; interrupted' if s['interrupted'] else ''}")
    if "sim" in s:
        print(f"  sim: {s['sim']['transmissions']} transmissions, {s['sim']['edges']} edges -> {s['sim']['timeline']}, "
              f"{s['sim']['sent']}")
    if "link" in s:
        L = s["link"]
        print(f"  link: {L['acked']} acked, {L['nak']} NAK, {L['timeouts']} timeouts, {L['resends']} resends, "
              f"{L['busy']} busy; dropped: {L['dropped_queue_full']} queue full, {L['dropped_timeout']} timeout, "
              f"{L['dropped_busy']} busy, {L['dropped_nak']} NAK; {L['opens']} opens, {L['open_failures']} failed "
              f"opens, {L['port_errors']} port errors, {L['rx_rejected']} bad replies, {L['queued']} left queued")
    sys.stdout.flush()
