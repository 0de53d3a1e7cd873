"""The goodput curve (issue 14, item 4): payload bits/s against t_p and distance, per mode, measured
by simulate -> receive -> score (``evaluate.run_scenario``, on the sweep of ``host/sweep.py``).

Information per value (the rule): a value is a float5 reading, 5 decimal digits, so
``BITS_PER_VALUE`` = log2(10^5) = 16.61 bits; the sensor and axis digits are the header and are not
counted. A mode-1 transmission carries 1 value (the same message on every LED), a mode-2
transmission 3 (x, y, z on LEDs 1-3; the sensor type on LED 4 is not counted).

Airtime of a transmission: from its first copy's start to its last copy's end, plus the link's
transmission gap G_T before the next one (sending back to back). Goodput at a point = MAR x
values per transmission x ``BITS_PER_VALUE`` / the mean airtime of the value transmissions sent;
a point *meets* the target when MAR >= 99.9 % and no ok message lied (``wrong_ok`` = 0 and
``phantom_ok`` = 0). MAR counts every scored message of the runs (values and predefined texts).

Latency of a value: stream time from the start of its transmission to the emission of the first
ok message that carries it (mode 1: the vote across LEDs or any LED's own; mode 2: the last of
its three values).

Points: the lab panel (``outdoor-d*``, daylight, the scenario's mode replaced) at ``distance_m``,
and the UAV (``uav-mode1`` / ``uav-mode2``) hovering at a fixed altitude. The message schedule is
scaled to the link: one reading every 30 G_T (3 s at the paper's t_p = 2 ms, as the scenarios),
the first at 2 G_T, so a short run holds as many readings at every t_p. Every result records its
seeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

BITS_PER_VALUE = 5 * math.log2(10)  # float5: five decimal digits
VALUES_PER_TX = {1: 1, 2: 3}
MAR_TARGET = 99.9
RIGS = ("lab", "uav")


@dataclass(frozen=True)
class Point:
    rig: str  # lab | uav
    mode: int  # 1 | 2
    distance_m: float
    t_p_us: int
    codebook: str  # a YAML path or a shipped name (npulse.data.resolve)


def codebook_name(t_p_us: int, checked: bool = False) -> str:
    """The shipped codebook of the paper's 90 symbols at ``t_p_us`` (2000: paper-90 itself);
    ``checked``: its checked framing (paper-90-checked, paper-90-checked-tp100us)."""
    if t_p_us == 2000:
        return "paper-90-checked" if checked else "paper-90"
    return f"paper-90-checked-tp{t_p_us}us" if checked else f"paper-90-tp{t_p_us}us"


def scenario_for(point: Point, link, readings: int):
    """(Scenario, duration_s): the point's rig at its distance, the schedule scaled to ``link``."""
    from .sim.scenarios import get_scenario

    period_s = 30 * link.G_T / 1e6
    first_s = 2 * link.G_T / 1e6
    if point.rig == "lab":
        base = replace(get_scenario("outdoor-d2"), distance_m=float(point.distance_m), mode=point.mode)
    else:
        base = replace(get_scenario(f"uav-mode{point.mode}"), altitude_m=(float(point.distance_m),) * 2)
    name = f"{point.rig}-d{point.distance_m:g}-mode{point.mode}"
    scn = replace(base, name=name, online_period_s=period_s, first_s=first_s)
    return scn, first_s + readings * period_s


def run_point(job) -> dict:
    """One run of one point: a small dict (what the sweep returns from a worker process)."""
    point, seed, readings, preset = job
    from npulse.data import resolve
    from npulse.protocol.codebook import load_codebook
    from npulse.protocol.generated import Paper90Codec

    from .evaluate import run_scenario

    cb = Paper90Codec.codebook() if point.codebook == "paper-90" else load_codebook(resolve("codebook", point.codebook))
    value_len = 6 if point.mode == 2 else 7  # a value message's symbols (axis + float5; mode 1: + sensor)
    scn, duration = scenario_for(point, cb.link, readings)
    r = run_scenario(scn, seed, duration, codebook=cb, sensor_preset=preset)
    airtimes, latencies = [], []
    for tr in r.truth["transmissions"]:
        if not tr["complete"] or tr["mode"] != point.mode or not _is_value(tr, value_len):
            continue
        start = min(c["start_us"] for c in tr["copies"])
        end = max(c["end_us"] for c in tr["copies"])
        airtimes.append(end - start + cb.link.G_T)
        lat = _latency(r.messages, tr, start, end + cb.link.G_T)
        latencies.append(lat)
    sc = r.score
    return {"point": point, "seed": seed, "messages_sent": sc.messages_sent, "messages_ok": sc.messages_ok,
            "wrong_ok": sc.wrong_ok, "phantom_ok": sc.phantom_ok, "events": r.events, "airtimes_us": airtimes,
            "latencies_us": latencies, "duration_s": r.duration_s, "lies": sc.lies}


def _is_value(tr: dict, value_len: int) -> bool:
    """A transmission of readings (mode 1 / 2 values), not a predefined text: its longest copies
    hold ``value_len`` digits (a check symbol, when the framing has one, is not in the truth's symbols)."""
    syms = [s for c in tr["copies"] for s in c["symbols"]]
    longest = max((len(c["symbols"]) for c in tr["copies"]), default=0)
    return bool(syms) and all(s.isdigit() for s in syms) and longest == value_len


def _latency(msgs, tr: dict, start: int, until: int) -> float | None:
    """Stream time (µs) from ``start`` to the first ok message carrying the transmission's values
    (mode 2: the last of the three); None when none came before ``until`` + the copy gap."""
    want = {tuple(c["symbols"]) for c in tr["copies"] if len(c["symbols"]) > 1}  # the values, not LED 4's type
    got: dict[tuple, int] = {}
    for m in msgs:
        if m.status != "ok" or not (start - 1000 <= m.start_us <= until):
            continue
        s = tuple(m.symbols)
        if s in want and (s not in got or m.t_us < got[s]):
            got[s] = m.t_us
    if not got or (tr["mode"] == 2 and len(got) < len(want)):
        return None
    return float(max(got.values()) - start)


def summarize(point: Point, runs: list[dict]) -> dict:
    """One CSV row: MAR, lies, goodput and latency of a point over its runs."""
    sent = sum(r["messages_sent"] for r in runs)
    ok = sum(r["messages_ok"] for r in runs)
    mar = 100.0 * ok / sent if sent else float("nan")
    wrong, phantom = sum(r["wrong_ok"] for r in runs), sum(r["phantom_ok"] for r in runs)
    air = [a for r in runs for a in r["airtimes_us"]]
    lat_all = [x for r in runs for x in r["latencies_us"]]
    lat = [x for x in lat_all if x is not None]
    air_ms = float(np.mean(air)) / 1000 if air else float("nan")
    good = (mar / 100.0) * VALUES_PER_TX[point.mode] * BITS_PER_VALUE / (air_ms / 1000) if air else float("nan")
    meets = bool(sent and mar >= MAR_TARGET and wrong == 0 and phantom == 0)
    return {"rig": point.rig, "mode": point.mode, "distance_m": point.distance_m, "t_p_us": point.t_p_us,
            "codebook": point.codebook, "seeds": " ".join(str(r["seed"]) for r in runs), "runs": len(runs),
            "messages_sent": sent, "messages_ok": ok, "MAR": round(mar, 3), "wrong_ok": wrong, "phantom_ok": phantom,
            "meets": meets, "bits_per_value": round(BITS_PER_VALUE, 3), "values_per_tx": VALUES_PER_TX[point.mode],
            "airtime_ms": round(air_ms, 3), "goodput_bps": round(good, 2),
            "latency_ms_median": round(float(np.median(lat)) / 1000, 2) if lat else float("nan"),
            "latency_ms_max": round(float(np.max(lat)) / 1000, 2) if lat else float("nan"),
            "values_late_or_lost": len(lat_all) - len(lat)}


def sweep(points: list[Point], seeds: list[int], readings: int, preset: str | None, jobs: int = 1,
          scheduler: str | None = None, progress=None) -> list[dict]:
    """Every point x seed on the sweep (``host/sweep.py``); one summary row per point, in order."""
    from .sweep import run_jobs

    work = [(p, s, readings, preset) for p in points for s in seeds]
    res = run_jobs(run_point, work, jobs, scheduler, progress)
    return [summarize(p, [r for r in res if r["point"] == p]) for p in points]


# the paper's point (issue 14's measurement at t_p = 2 ms) and the field's anchors (issue 14), bits/s
PAPER_POINT = {1: 34.0, 2: 94.0}
ANCHORS = (("smart visual beacons, indoors", 4000.0), ("lossless at 100 m, sunlight", 500.0),
           ("EventOCC, static", 114_000.0))
