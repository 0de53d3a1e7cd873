"""``npulse encode``: a message -> symbols -> pulse counts -> timeline and its duration."""

from __future__ import annotations

from npulse.data import resolve
from npulse.protocol import messages
from npulse.protocol.auth import read_key_file, sign_transmissions
from npulse.protocol.codebook import Codebook, load_codebook
from npulse.protocol.errors import EncodeError
from npulse.protocol.messages import Transmission
from npulse.protocol.schemes import SCHEMES, effective
from npulse.protocol.check import rule_of
from npulse.protocol.droneid import header_counts
from npulse.protocol.timeline import build_timeline

from .output import check_output_file, emit_json, ms


def register(sub) -> None:
    p = sub.add_parser("encode", help="encode a message and show its symbols, pulses and duration")
    p.add_argument("--codebook", required=True, metavar="FILE|NAME",
                   help="codebook YAML, or the name of a shipped one (paper-90, hello)")
    p.add_argument("--mode", type=int, choices=(1, 2, 3), required=True)
    p.add_argument("--sensor", metavar="NAME", help="sensor name or code (modes 1, 2)")
    p.add_argument("--axis", choices=("x", "y", "z"), help="axis (mode 1; mode 2 with one value)")
    p.add_argument("--value", metavar="FLOAT", help="value (mode 1), or X,Y,Z (mode 2)")
    p.add_argument("--message", action="append", metavar="TEXT",
                   help="predefined message or word (mode 1); repeat for one message per LED (mode 2)")
    p.add_argument("--scheme", choices=SCHEMES, default="dynamic")
    p.add_argument("--saturate", action="store_true", help="clamp out-of-range values instead of failing")
    p.add_argument("--json", action="store_true")
    p.add_argument("--timeline", metavar="OUT.csv", help="write the LED edges as CSV led,t_us,level")
    p.add_argument("--key-file", metavar="FILE", help="codebooks with link.auth: the key (64 hex digits) the "
                   "counter and tag symbols are made with (SPEC.md 1, Authentication)")
    p.add_argument("--counter", type=int, default=0, help="codebooks with link.auth: the first message counter")
    p.add_argument("--drone", type=int, metavar="ID", default=None,
                   help="transmitter ID 1..D sent in every copy's header (codebooks with link.drone_ids, "
                        "e.g. paper-90-drones; required there)")
    p.set_defaults(func=run)


def transmission_from_args(cb: Codebook, args) -> Transmission:
    if args.mode == 3:
        if args.value is not None or args.message:
            raise EncodeError("mode 3 sends LED IDs; it takes no --value or --message")
        return messages.mode3_ids(cb)
    if args.message and args.value is not None:
        raise EncodeError("give either --value or --message, not both")
    if args.message:
        return messages.offline(cb, args.message, mode=args.mode)
    if args.value is None or args.sensor is None:
        raise EncodeError(f"mode {args.mode} needs --sensor and --value (or --message)")
    values = [_float(v) for v in args.value.split(",")]
    if args.mode == 1:
        if len(values) != 1 or args.axis is None:
            raise EncodeError("mode 1 needs --axis and one --value")
        return messages.mode1_value(cb, args.sensor, args.axis, values[0], args.saturate)
    if len(values) == 3:
        return messages.mode2_values(cb, args.sensor, values, args.saturate)
    if len(values) == 1 and args.axis:
        return messages.mode2_values(cb, args.sensor, {args.axis: values[0]}, args.saturate)
    raise EncodeError("mode 2 needs --value X,Y,Z, or one --value with --axis")


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise EncodeError(f"--value {text!r} is not a number") from None


def run(args) -> int:
    check_output_file(args.timeline, "--timeline")
    cb = load_codebook(resolve("codebook", args.codebook))
    tr = transmission_from_args(cb, args)
    if cb.link.auth is not None:  # authenticated framing: counter and tag symbols after the data
        if not args.key_file:
            raise EncodeError(f"codebook {cb.name!r} has link.auth: give --key-file")
        (tr,), _ = sign_transmissions(cb, [tr], read_key_file(args.key_file), args.counter)
    ecb, _ = effective(cb, args.scheme)
    tl = build_timeline(cb, [tr], args.scheme, drone=args.drone)
    leds = []
    for led, names in enumerate(tr.per_led):
        first = next((c for c in tl.copies if c.led == led and c.copy == 0), None)
        last = max((c.end_us for c in tl.copies if c.led == led), default=0)
        pulses = [ecb.symbol(n).pulses for n in names]
        rule = rule_of(ecb)  # checked framing: the check symbol's pulses after the data (SPEC.md 1)
        head = header_counts(cb.link, args.drone) if pulses else []  # transmitter ID before the data
        leds.append({"led": led + 1, "symbols": list(names), "pulses": pulses,
                     "drone_pulses": head[0] if head else None,
                     "check_pulses": rule.check_count(head + pulses) if rule is not None and pulses else None,
                     "duration_us": first.slot_us if first else 0, "transmission_end_us": last})
    report = {
        "codebook": cb.name, "fingerprint": cb.fingerprint, "mode": args.mode, "scheme": args.scheme,
        "label": tr.label, "t_p_us": cb.link.t_p, "B_us": cb.link.B, "G_us": cb.link.G,
        "redundancy": cb.link.redundancy, "drone": args.drone, "leds": leds,
        "duration_us": max(l["duration_us"] for l in leds),
        "transmission_us": max(l["transmission_end_us"] for l in leds),
        "edges": sum(len(e) for e in tl.edges),
    }
    if args.timeline:
        tl.to_csv(args.timeline)
        report["timeline"] = args.timeline
    if args.json:
        emit_json(report)
        return 0
    print(f"{tr.label} — codebook {cb.name} ({cb.fingerprint}), mode {args.mode}, scheme {args.scheme}")
    for l in leds:
        if not l["symbols"]:
            print(f"  LED {l['led']}: dark")
            continue
        n = len(l["symbols"])
        h = l["drone_pulses"] or 0
        if args.scheme == "fixed":
            form = f"{n + (1 if l['check_pulses'] else 0) + (1 if h else 0)} frames x {cb.frame_periods} t_p"
        elif args.scheme == "ascii":
            form = "9 t_p per character"
        else:
            k = l["check_pulses"] or 0
            form = f"{sum(l['pulses']) + k + h} t_p + {n + (1 if k else 0) + (1 if h else 0)}B"
        print(f"  LED {l['led']}: {' '.join(l['symbols'])}")
        check = f" + check {l['check_pulses']}" if l["check_pulses"] else ""
        head = f"drone {h} + " if h else ""
        print(f"         pulses {head}{l['pulses']}{check}: {form} -> {ms(l['duration_us'])} per copy")
    print(f"duration {ms(report['duration_us'])} per copy; {cb.link.redundancy} copies end at "
          f"{ms(report['transmission_us'])}")
    if args.timeline:
        print(f"timeline ({report['edges']} edges) written to {args.timeline}")
    return 0
