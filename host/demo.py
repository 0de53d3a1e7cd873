"""``npulse demo``: the transmit side end to end, with no hardware.

Messages -> symbols -> pulse timeline (the model the firmware follows) -> the reference decoder,
with every edge jittered within the spec's bound (seeded) — shows durations and the round trip.
"""

from __future__ import annotations

import numpy as np

from npulse.protocol import messages
from npulse.protocol.decoder import decode_edges
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from .output import ms


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the transmit-side demo (no hardware needed)")
    p.add_argument("--seed", type=int, default=1, help="seed of the edge jitter (default 1)")
    p.add_argument("--scheme", choices=("fixed", "dynamic", "ascii"), default="dynamic")
    p.set_defaults(func=run)


def jitter_edges(edges: list[np.ndarray], bound_us: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Move every edge by a uniform offset in [-bound, +bound] µs (order is kept: bound < t_on / 2)."""
    return [np.maximum(e + rng.integers(-bound_us, bound_us + 1, size=e.size), 0) for e in edges]


def run(args) -> int:
    cb = Paper90Codec.codebook()
    rng = np.random.default_rng(args.seed)
    trs = [
        messages.mode1_value(cb, "gyroscope", "x", 0.258),
        messages.mode2_values(cb, "accelerometer", (0.12, -9.81, 0.53)),
        messages.mode3_ids(cb),
        messages.offline(cb, ["Low battery"]),
        messages.offline(cb, ["Collision warning", "Target detected", "IMU fault", "Telemetry link lost"], mode=2),
    ]
    tl = build_timeline(cb, trs, args.scheme)
    print(f"npulse demo — transmit side (simulated link: protocol timeline model), codebook {cb.name} "
          f"({cb.fingerprint}), scheme {args.scheme}, seed {args.seed}")
    print(f"t_p = {ms(cb.link.t_p)}, B = {ms(cb.link.B)}, G = {ms(cb.link.G)}, G_T = {ms(cb.link.G_T)}, "
          f"R = {cb.link.redundancy}, P = {cb.link.leds}\n")
    for ti, (tr, start) in enumerate(zip(trs, tl.transmission_starts)):
        print(f"[{ti + 1}] mode {tr.mode}: {tr.label}  (starts at {ms(start)})")
        for led, names in enumerate(tr.per_led):
            copy = next((c for c in tl.copies if c.transmission == ti and c.led == led), None)
            if copy is None:
                print(f"    LED {led + 1}: dark")
                continue
            pulses = [cb.symbol(n).pulses for n in names]
            print(f"    LED {led + 1}: {' '.join(names):<30} pulses {pulses} -> {ms(copy.slot_us)} per copy")
    jitter = cb.link.jitter_us
    noisy = jitter_edges(tl.edges, jitter, rng)
    result = decode_edges(cb, noisy, args.scheme)
    print(f"\ntimeline: {sum(len(e) for e in tl.edges)} edges, {ms(tl.end_us - cb.link.G_T)} in all")
    print(f"decoded after jittering every edge by up to ±{jitter} µs (the spec's bound):")
    per_led = result.messages
    n_ok = sum(m.status == "ok" for m in per_led)
    for m in per_led:
        print(f"    {ms(m.start_us):>10}  LED {m.leds[0] + 1}  {m.status:<10} {m.agree}/{m.copies} copies  "
              f"{m.content.describe()}")
    sent = sum(1 for tr in trs for names in tr.per_led if names)
    print(f"\n{n_ok}/{len(per_led)} LED messages decoded ok ({sent} sent)")
    return 0 if n_ok == len(per_led) == sent else 1
