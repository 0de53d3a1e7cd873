"""Several drones in one view (scenario ``uav-two-drones``): bodies, their IDs, schedules and truth.

Layout rule. Drone k has its own hover motion (scene.HoverMotion), kite LEDs and transmitter; its
LEDs are the simulator's LEDs 4k..4k+3 (global index ``k * P + led``). The two bodies are
``separation_m`` apart (drawn uniformly in the scenario's range per seed), along a direction within
±20° of the image x axis, centred on the optical axis, at a common altitude drawn so that both
kites stay in the field of view (h >= (s/2 + 1.1 m) / (0.9 x half-width per metre)), each drone
±1 m from it. Drone IDs are distinct, drawn from 1..D of the codebook (``link.drone_ids``), or None
for a codebook without IDs. Schedules are independent: each drone draws its own readings, and the
second starts its online readings a random 0..0.4 s after the first (so transmissions mostly overlap
in time, the hard case), with its own rotation of the offline messages. Units: m, µs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from npulse.protocol.timeline import Timeline, build_timeline

from .scene import HoverMotion, Rig, kite_leds


@dataclass
class FleetRig:
    """Several rigs seen as one: ``led_camera`` stacks their LEDs (rig k: LEDs k*P .. k*P + P - 1)."""

    rigs: list[Rig]
    drone_ids: list[int | None]
    separation_m: float
    props: None = None  # the fleet scenario flies without propeller events (host/sim/scenarios.py)
    extra: dict = field(default_factory=dict)

    @property
    def motion(self):
        return self.rigs[0].motion  # the first drone's pose stands for the rig in the single-body truth fields

    @property
    def leds_body(self) -> np.ndarray:
        return np.concatenate([r.leds_body for r in self.rigs])

    @property
    def normal_body(self) -> np.ndarray:
        return self.rigs[0].normal_body

    @property
    def led_cd(self) -> float:
        return self.rigs[0].led_cd

    def led_camera(self, t_s: np.ndarray):
        parts = [r.led_camera(t_s) for r in self.rigs]
        return np.concatenate([p for p, _ in parts], axis=1), np.concatenate([c for _, c in parts], axis=1)

    def describe(self) -> list[dict]:
        return [{"drone": d, "leds": list(range(k * len(r.leds_body), (k + 1) * len(r.leds_body))),
                 "motion": r.motion.describe()} for k, (r, d) in enumerate(zip(self.rigs, self.drone_ids))]


def draw_fleet(scn, cam, rng: np.random.Generator, cb) -> tuple[FleetRig, float]:
    """The bodies of a ``drones > 1`` scenario (module doc); returns (rig, common altitude)."""
    n = scn.drones
    s = float(rng.uniform(*scn.separation_m))
    half_w = 0.5 * cam.width / cam.f_px  # half field width per metre of range
    h_min = (s / 2 + 1.1) / (0.9 * half_w)
    lo, hi = max(scn.altitude_m[0], h_min), max(scn.altitude_m[1], h_min + 5.0)
    h = float(rng.uniform(lo, hi))
    phi = float(rng.uniform(-math.radians(20), math.radians(20)))
    D = cb.link.drone_ids
    ids: list[int | None] = ([int(i) for i in rng.choice(np.arange(1, D + 1), n, replace=False)]
                             if D is not None and D >= n else [None] * n)
    rigs = []
    for k in range(n):
        alt = h + float(rng.uniform(-1.0, 1.0))
        motion = HoverMotion.draw(rng, alt, scn.drift_m, 0.4, scn.yaw_rate_dps, 2.0, scn.vib_mm, scn.vib_deg,
                                  (20.0, 60.0))
        off = (k - (n - 1) / 2) * s  # bodies along the line through the optical axis
        motion.center0 = np.array([off * math.cos(phi), off * math.sin(phi), alt])
        rigs.append(Rig(kite_leds() + np.array([0.0, 0.0, 0.15]), np.array([0.0, 0.0, 1.0]), motion, scn.led_cd))
    return FleetRig(rigs, ids, s), h


def fleet_timelines(scn, cb, rig: FleetRig, seed_seq: np.random.SeedSequence, duration_us: int, altitude: float,
                    schedule) -> list[Timeline]:
    """One timeline per drone: its own schedule (random readings, start offset, offline order) and ID."""
    out = []
    for k, (r, d) in enumerate(zip(rig.rigs, rig.drone_ids)):
        rng = np.random.default_rng(seed_seq.spawn(1)[0])
        first = scn.first_s + (float(rng.uniform(0.0, 0.4)) if k else 0.0)
        rot = k * 2 % max(1, len(scn.offline))
        own = replace(scn, first_s=first, offline=tuple(scn.offline[rot:]) + tuple(scn.offline[:rot]))
        trs = schedule(own, cb, rng, duration_us, altitude)
        out.append(build_timeline(cb, trs, scn.scheme, drone=d))
    return out


def truth_transmissions(timelines: list[Timeline], drone_ids: list[int | None], leds: int, T: int) -> list[dict]:
    """Ground truth of every transmission of every drone: ``index`` runs over all drones, ``drone`` is
    the sender's ID (None: the codebook has none), ``body`` its index (0-based), copies name global LEDs."""
    out = []
    for k, (tl, d) in enumerate(zip(timelines, drone_ids)):
        for i, tr in enumerate(tl.transmissions):
            copies = [c for c in tl.copies if c.transmission == i]
            out.append({
                "index": len(out), "mode": tr.mode, "label": tr.label, "body": k, "drone": d,
                "requested_start_us": tr.start_us, "start_us": int(tl.transmission_starts[i]),
                "per_led": [list(m) for m in tr.per_led], "leds": [k * leds + j for j in range(leds)],
                "complete": all(c.end_us <= T for c in copies),
                "copies": [{"led": k * leds + c.led, "copy": c.copy, "start_us": int(c.start_us),
                            "end_us": int(c.end_us), "slot_us": int(c.slot_us), "drone": d,
                            "symbols": list(c.symbols)} for c in copies],
            })
    return out
