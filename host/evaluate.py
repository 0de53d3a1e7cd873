"""Simulate -> decode -> score: one run of a named scenario, and the paper's Table I.

``run_scenario`` streams the simulator's events into the receiver (bounded memory) and scores the
messages against the simulator's ground truth with SAR / MAR (host/receiver/score.py). Every result
records its scenario, seed, duration and receiver configuration.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from npulse.protocol.generated import Paper90Codec

from .receiver import Receiver, ReceiverConfig
from .receiver.score import Score, TruthCopy, score


@dataclass(frozen=True)
class Row:
    label: str
    scenarios: tuple[str, ...]
    paper_sar: tuple[float, float]
    paper_mar: tuple[float, float] | None  # None: not legible in our copy of the paper


def _outdoor(lo: float, hi: float, include_hi: bool = False) -> tuple[str, ...]:
    ds = [2.0 + 0.5 * i for i in range(27)]
    return tuple(f"outdoor-d{d:g}" for d in ds if lo <= d < hi or (include_hi and d == hi))


TABLE1 = (
    Row("Indoor, lights on", ("indoor-lamps",), (96.43, 2.12), (100.0, 0.0)),
    Row("Indoor, lights off", ("indoor-dark",), (100.0, 0.0), (100.0, 0.0)),
    Row("Outdoor, d in [2, 6) m", _outdoor(2, 6), (98.86, 1.27), (100.0, 0.0)),
    Row("Outdoor, d in [6, 9) m", _outdoor(6, 9), (98.07, 1.05), (100.0, 0.0)),
    Row("Outdoor, d in [9, 12) m", _outdoor(9, 12), (95.59, 2.64), None),
    Row("Outdoor, d in [12, 15] m", _outdoor(12, 15, True), (87.32, 2.88), (100.0, 0.0)),
    Row("UAV, mode 1 (single message)", ("uav-mode1",), (68.18, 3.39), (100.0, 0.0)),
    Row("UAV, mode 2 (multi-channel)", ("uav-mode2",), (71.71, 2.74), (93.48, 1.80)),
    Row("UAV, mode 3 (ID-based)", ("uav-mode3",), (84.95, 2.53), (97.26, 0.23)),
    Row("UAV, mode 2, ASCII (ablation)", ("uav-mode2-ascii",), (32.09, 5.30), (42.73, 4.11)),
)


@dataclass
class RunResult:
    scenario: str
    seed: int
    duration_s: float
    score: Score
    events: int
    sim_s: float
    decode_s: float
    messages: list
    truth: dict

    def to_dict(self) -> dict:
        return {"scenario": self.scenario, "seed": self.seed, "duration_s": self.duration_s, **self.score.to_dict(),
                "events": self.events, "sim_s": round(self.sim_s, 3), "decode_s": round(self.decode_s, 3),
                "lies": self.score.lies}  # each wrong / phantom ok message: when, which LED, what was sent


def truth_copies(truth: dict) -> tuple[list[TruthCopy], dict[int, int]]:
    """The transmitted copies of every complete transmission, and each transmission's mode."""
    copies, modes = [], {}
    for tr in truth["transmissions"]:
        if not tr["complete"]:
            continue
        modes[tr["index"]] = tr["mode"]
        for c in tr["copies"]:
            copies.append(TruthCopy(c["led"], tr["index"], c["copy"], c["start_us"], c["end_us"], tuple(c["symbols"]),
                                    tr.get("drone"), tr.get("body")))
    return copies, modes


def cut_copies(truth: dict) -> tuple[list[TruthCopy], dict[int, int]]:
    """The planned copies of every transmission cut by the end of the run (``complete: false``):
    sent, so an ok message then is neither phantom nor wrong if it matches, but not scored."""
    copies, modes = [], {}
    for tr in truth["transmissions"]:
        if tr["complete"]:
            continue
        modes[tr["index"]] = tr["mode"]
        for c in tr["copies"]:
            copies.append(TruthCopy(c["led"], tr["index"], c["copy"], c["start_us"], c["end_us"], tuple(c["symbols"]),
                                    tr.get("drone"), tr.get("body")))
    return copies, modes


def led_positions_from(truth: dict):
    ts = np.asarray(truth["samples"]["t_us"], dtype=np.int64)
    px = np.asarray(truth["samples"]["led_px"], dtype=float)

    def at(t_us: int) -> np.ndarray:
        i = int(np.clip(np.searchsorted(ts, t_us), 0, len(ts) - 1))
        return px[i]

    return at


def receiver_config(truth: dict, **overrides) -> ReceiverConfig:
    cam = truth["camera"]
    cfg = ReceiverConfig(width=int(cam.get("width", 1280)), height=int(cam.get("height", 720)),
                         scheme=truth["scheme"], leds=int(truth["leds"]["count"]))
    return replace(cfg, **overrides) if overrides else cfg


def run_scenario(name: str, seed: int = 0, duration_s: float | None = None, *, codebook=None,
                 sensor_preset: str | None = None, auth_key: bytes | None = None, **cfg_overrides) -> RunResult:
    """Simulate ``name`` and decode it; ``codebook`` (a ``Codebook``, default paper-90) is used by
    both the simulated transmitter and the receiver; ``sensor_preset`` names a sim bias preset;
    ``auth_key``: a codebook with link.auth is signed and verified with it (SPEC.md 1)."""
    from .sim.engine import World

    cb = codebook if codebook is not None else Paper90Codec.codebook()
    t0 = time.perf_counter()
    world = World(name, seed, duration_s, codebook=cb, sensor_preset=sensor_preset, auth_key=auth_key)
    truth0 = {"camera": world.cam.to_dict(), "scheme": world.scn.scheme, "leds": {"count": world.P}}
    rx = Receiver(cb, receiver_config(truth0, **cfg_overrides),
                  key=(auth_key if auth_key is not None else bytes(32)) if cb.link.auth else None)
    msgs = []
    sim_s = dec_s = 0.0
    n = 0
    it = world.iter_events()
    while True:
        a = time.perf_counter()
        ev = next(it, None)
        b = time.perf_counter()
        sim_s += b - a
        if ev is None:
            break
        n += ev.size
        msgs += rx.feed(ev)
        dec_s += time.perf_counter() - b
    a = time.perf_counter()
    msgs += rx.flush()
    dec_s += time.perf_counter() - a
    truth = world.truth()
    copies, modes = truth_copies(truth)
    cut, cut_modes = cut_copies(truth)
    sc = score(copies, {**modes, **cut_modes}, msgs, led_positions_from(truth), unscored=cut)
    return RunResult(name, seed, world.duration_us / 1e6, sc, n, sim_s, dec_s, msgs, truth)


def mean_std(values: list[float]) -> tuple[float, float]:
    vals = [v for v in values if not math.isnan(v)]
    if not vals:
        return float("nan"), float("nan")
    return float(np.mean(vals)), float(np.std(vals))


def fmt_pm(ms: tuple[float, float] | None) -> str:
    if ms is None:
        return "n/a"
    return f"{ms[0]:.2f} ± {ms[1]:.2f}"
