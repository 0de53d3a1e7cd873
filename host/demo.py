"""``npulse demo`` (``make demo``): the whole link on one machine, no hardware.

Real ArduSub telemetry (tests/data/mavlink/ardusub_rov_real.tlog, shipped in the wheel as
``npulse.data``'s ``mavlink`` file) -> the MAVLink bridge (one
mode-1 reading every 3 s) -> the transmitter: the firmware in the emulator (simavr) when the AVR
toolchain is installed, else the protocol's timeline model -> the simulated event camera watching
the UAV at 20 m (propellers, vibration, overcast sky) -> the receiver -> MAVLink out on loopback
(NAMED_VALUE_FLOAT / STATUSTEXT, received back by a pymavlink listener). It prints the original and
decoded values side by side with SAR / MAR and writes ``out/report.md`` with plots.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from npulse.protocol.decoder import decode_edges
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import read_edges_csv

from .output import ms

TLOG_NAME = "ardusub_rov_real.tlog"
BRIDGE_PERIOD_S = 3.0


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the end-to-end demo: telemetry -> LEDs -> event camera -> MAVLink")
    p.add_argument("--seed", type=int, default=1, help="simulation seed (default 1)")
    p.add_argument("--log-seconds", type=float, default=15.0, help="seconds of the telemetry log (default 15)")
    p.add_argument("--altitude", type=float, default=20.0, help="UAV altitude in m (default 20)")
    p.add_argument("--transmitter", choices=("auto", "firmware", "model"), default="auto")
    p.add_argument("--mavlink-out", default="udpout:127.0.0.1:14550")
    p.add_argument("-o", "--out", default="out", help="report folder (default out/)")
    p.set_defaults(func=run)


class Progress:
    """A progress bar on stderr: redrawn in place on a terminal (at most 4 times a second), one line
    per quarter otherwise."""

    def __init__(self, label: str, total: float):
        self.label, self.total, self.t0 = label, total, time.time()
        self.tty = sys.stderr.isatty()
        self.last_draw = 0.0
        self.last_quarter = -1

    def update(self, done: float, force: bool = False) -> None:
        f = min(1.0, done / self.total) if self.total else 1.0
        now = time.time()
        line = f"  {self.label:<20} [{'#' * int(30 * f):<30}] {100 * f:5.1f} %  {now - self.t0:5.1f} s"
        if self.tty:
            if force or now - self.last_draw >= 0.25:
                sys.stderr.write("\r" + line)
                sys.stderr.flush()
                self.last_draw = now
        elif int(4 * f) > self.last_quarter:
            self.last_quarter = int(4 * f)
            sys.stderr.write(line + "\n")

    def done(self) -> None:
        self.update(self.total, force=True)
        if self.tty:
            sys.stderr.write("\n")


def run(args) -> int:
    from npulse.host.bridge.cli import run as bridge_run
    from npulse.host.cli import build_parser
    from npulse.host.evaluate import led_positions_from
    from npulse.host.ground.publish import GroundPublisher
    from npulse.host.ground.relay import Relay
    from npulse.host.receiver import Receiver, ReceiverConfig
    from npulse.host.receiver.score import TruthCopy, score
    from npulse.host.sim.engine import World
    from npulse.host.sim.scenarios import get_scenario

    from . import fwemu

    from npulse.data import data_file

    from .errors import DemoError

    if not (args.log_seconds >= BRIDGE_PERIOD_S):  # also NaN
        raise DemoError(f"--log-seconds {args.log_seconds:g}: the bridge sends one reading every "
                        f"{BRIDGE_PERIOD_S:g} s, so at least {BRIDGE_PERIOD_S:g} s of the log are needed")
    if not (args.altitude > 0):
        raise DemoError(f"--altitude {args.altitude:g}: must be > 0 m")
    tlog = data_file("mavlink", TLOG_NAME)
    cb = Paper90Codec.codebook()
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DemoError(f"-o {args.out}: cannot create the report folder: {exc.strerror or exc}") from None
    print(f"npulse demo — seed {args.seed}, codebook {cb.name} ({cb.fingerprint}), report in {out}/")

    # 1. air side: telemetry log -> bridge -> what the LEDs must send
    bargs = build_parser().parse_args(["bridge", "--mavlink", str(tlog), "--fast", "--mode", "1", "--period",
                                       f"{BRIDGE_PERIOD_S:g}", "--duration", str(args.log_seconds),
                                       "--sim", str(out / "bridge"), "-q"])
    print(f"[1/4] bridge: {tlog.name}, first {args.log_seconds:g} s, one mode-1 reading every {BRIDGE_PERIOD_S:g} s")
    bridge_run(bargs)
    sent = json.loads((out / "bridge" / "sent.json").read_text())
    trs = sent["transmissions"]
    if not trs:
        raise DemoError(f"the bridge sent nothing from the first {args.log_seconds:g} s of {tlog.name}")
    model_edges = read_edges_csv(out / "bridge" / "timeline.csv", leds=cb.link.leds)

    # 2. transmitter
    why = fwemu.toolchain_missing() if args.transmitter != "model" else "not requested"
    if args.transmitter == "firmware" and why:
        raise fwemu.FirmwareEmulatorError(f"--transmitter firmware: {why}")
    if why is None:
        print("[2/4] transmitter: the firmware (build/firmware/npulse_tx.elf) in simavr")
        fwemu.build()
        span = int(max(t["end_us"] for t in trs)) + 4_000_000
        fw = fwemu.run(fwemu.script(cb, trs, 3_000_000), span, out)
        t0 = min(int(e[0]) for e in fw if e.size)
        edges = [e - t0 + 200_000 for e in fw]  # the simulation starts 200 ms before the first edge
        dev = max(float(np.max(np.abs((f - f[0]) - (m - m[0])))) for f, m in zip(edges, model_edges) if f.size)
        source = f"firmware in simavr (edges within {dev:.1f} µs of the timeline model)"
    else:
        print(f"[2/4] transmitter: the protocol's timeline model (firmware emulator not used: {why})")
        edges = [e + 200_000 for e in model_edges]
        source = "protocol timeline model"
    duration = (max(int(e[-1]) for e in edges if e.size) + 300_000) / 1e6

    # 3. the event camera and the receiver, streamed
    scn = replace(get_scenario("uav-mode1"), name=f"demo-uav-{args.altitude:g}m",
                  description=f"UAV at {args.altitude:g} m", altitude_m=(args.altitude, args.altitude))
    world = World(scn, args.seed, duration, edges=edges)
    rx = Receiver(cb, ReceiverConfig(scheme="dynamic"))
    relay = Relay(cb)
    # the demo's identity and framing as before: system 42, MAVLink 1, a NAMED_VALUE_FLOAT for every value
    pub = GroundPublisher(args.mavlink_out, sysid=42, version=1, named_values="all")
    listener = _listener(args.mavlink_out)
    print(f"[3/4] event camera (simulated, UAV at {args.altitude:g} m, {duration:.1f} s) -> receiver -> "
          f"MAVLink {args.mavlink_out}")
    bar = Progress("simulate + decode", duration)
    msgs, items, n_events = [], [], 0
    for ev in world.iter_events():
        n_events += ev.size
        new = rx.feed(ev)
        msgs += new
        now = int(ev["t"][-1]) if ev.size else 0
        for m in new:
            items += relay.feed(m)
        items += relay.advance(now)
        pub.stream_time(now)
        bar.update(now / 1e6)
    for m in rx.flush():
        msgs.append(m)
        items += relay.feed(m)
    items += relay.flush()
    bar.done()
    for it in items:
        pub.publish(it)
    pub.close()
    heard = _drain(listener)

    # 4. compare and score: the truth is what the LEDs did (the reference decoder on their edges)
    truth = world.truth()
    ref = decode_edges(cb, edges)
    copies = [TruthCopy(c.led, i, 0, c.start_us, c.end_us, tuple(c.symbols))
              for i, c in enumerate(sorted(ref.copies, key=lambda c: (c.start_us, c.led)))]
    groups = _group_by_start(copies)
    truth_copies = [replace(c, transmission=g) for g, cs in enumerate(groups) for c in cs]
    sc = score(truth_copies, {g: 1 for g in range(len(groups))}, msgs, led_positions_from(truth))
    print(f"[4/4] {n_events:,} events; transmitter: {source}")
    print(f"\n{'time':>9}  {'field':<12} {'original':>12} {'sent (float5)':>14} {'decoded':>12}  via")
    rows = []
    t_first = edges[0][0] if edges[0].size else 0
    for k, tr in enumerate(trs):
        start = groups[k][0].start_us if k < len(groups) else None
        got = next((it for it in items if start is not None and abs(it.start_us - start) < 50_000), None)
        for v in tr["values"] or [{"name": tr.get("label"), "value": None, "expected": None}]:
            dec = got.value if got is not None and got.kind == "value" else (got.text if got else None)
            rows.append({"t_s": (start - t_first) / 1e6 if start else None, "name": v["name"],
                         "original": v["value"], "expected": v["expected"], "decoded": dec,
                         "ok": got is not None and (dec == v["expected"] or dec == tr.get("text"))})
            t = f"{rows[-1]['t_s']:.1f} s" if start else "?"
            orig = "" if v["value"] is None else f"{v['value']:.6g}"
            exp = "" if v["expected"] is None else f"{v['expected']:.6g}"
            print(f"{t:>9}  {str(v['name']):<12} {orig:>12} {exp:>14} {str(dec if dec is not None else '-'):>12}  "
                  f"{got.source if got else 'not decoded'}")
    print(f"\nSAR {sc.sar:.2f} %   MAR {sc.mar:.2f} %   ({sc.messages_ok}/{sc.messages_sent} messages, "
          f"{sc.symbols_ok}/{sc.symbols_sent} symbols); MAVLink: {len(items)} published, {heard} heard back "
          f"on loopback; {_warnings_line(rx.warnings)}")
    _report(out, args, source, sc, rows, truth, msgs, n_events, heard, len(items), rx.warnings)
    print(f"report: {out / 'report.md'}")
    return 0


def _warnings_line(warnings: list[str]) -> str:
    """``receiver warnings: none`` or ``receiver warnings (2): first; second``."""
    if not warnings:
        return "receiver warnings: none"
    return f"receiver warnings ({len(warnings)}): " + "; ".join(warnings)


def _group_by_start(copies):
    """Copies of one transmission on the 4 LEDs start together (mode 1): group by start time."""
    groups: list[list] = []
    for c in sorted(copies, key=lambda c: c.start_us):
        if groups and c.start_us - groups[-1][0].start_us < 1_000_000:
            groups[-1].append(c)
        else:
            groups.append([c])
    return groups


def _listener(url: str):
    from pymavlink import mavutil

    if not url.startswith("udpout:"):
        return None
    host_port = url.split(":", 1)[1]
    return mavutil.mavlink_connection(f"udpin:{host_port}")


def _drain(conn) -> int:
    if conn is None:
        return 0
    n, deadline = 0, time.time() + 1.0
    while time.time() < deadline:
        m = conn.recv_match(type=["NAMED_VALUE_FLOAT", "STATUSTEXT"], blocking=True, timeout=0.2)
        if m is not None:
            n += 1
    conn.close()
    return n


def _report(out: Path, args, source, sc, rows, truth, msgs, n_events, heard, published, warnings=()) -> None:
    from .extras import MissingExtraError, pyplot

    try:
        plt = pyplot("the demo's report plots")
    except MissingExtraError as exc:
        print(f"npulse demo: warning: plots skipped: {exc}", file=sys.stderr)
        plt = None
    if plt is not None:
        _plots(out, plt, rows, truth, msgs)
    lines = [f"# npulse demo report", "", f"- seed {args.seed}, UAV at {args.altitude:g} m, "
             f"{truth['duration_us'] / 1e6:.1f} s simulated, {n_events:,} events",
             f"- transmitter: {source}", f"- SAR {sc.sar:.2f} %, MAR {sc.mar:.2f} % "
             f"({sc.messages_ok}/{sc.messages_sent} messages)",
             f"- MAVLink out {args.mavlink_out}: {published} items published, {heard} heard back",
             f"- {_warnings_line(list(warnings))}", "",
             "| t (s) | field | original | sent (float5) | decoded |", "|---|---|---|---|---|"]
    for r in rows:
        t = f"{r['t_s']:.1f}" if r["t_s"] is not None else "?"
        lines.append(f"| {t} | {r['name']} | {r['original']} | {r['expected']} | {r['decoded']} |")
    if plt is not None:
        lines += ["", "![values](values.png)", "", "![LEDs](leds.png)"]
    lines += [""]
    (out / "report.md").write_text("\n".join(lines))


def _plots(out: Path, plt, rows, truth, msgs) -> None:
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ok = [r for r in rows if r["t_s"] is not None and r["original"] is not None]
    ax.plot([r["t_s"] for r in ok], [r["original"] for r in ok], "o", label="original (MAVLink)")
    dec = [r for r in ok if isinstance(r["decoded"], float)]
    ax.plot([r["t_s"] for r in dec], [r["decoded"] for r in dec], "x", ms=10, label="decoded from LEDs")
    for r in ok:
        ax.annotate(r["name"], (r["t_s"], r["original"]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("value (SI)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "values.png", dpi=110)
    plt.close(fig)
    px = np.asarray(truth["samples"]["led_px"])
    fig, ax = plt.subplots(figsize=(5, 4))
    for led in range(px.shape[1]):
        ax.plot(px[:, led, 0], px[:, led, 1], lw=1, label=f"LED {led + 1} (truth)")
    tr = [m.position for m in msgs if m.kind == "led" and m.status == "ok" and m.position]
    if tr:
        ax.plot([p[0] for p in tr], [p[1] for p in tr], "k+", label="decoded tracks")
    ax.invert_yaxis()
    ax.set_xlabel("x (px)")
    ax.set_ylabel("y (px)")
    ax.set_title("LED image positions")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "leds.png", dpi=110)
    plt.close(fig)
