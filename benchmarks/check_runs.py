"""Stressed simulate -> decode runs with the checked codebook (issue 13, "Numbers"): lies and pulse errors.

Usage: python benchmarks/check_runs.py --seeds 1313000 --runs 8 --jobs 2 -o runs.json
       python benchmarks/check_runs.py --dense --configs dark-lab-tp500-mode2,uav-60m-mode3 --seeds 1515000 --runs 40 -o d.jsonl

Each run is ``npulse.host.evaluate.run_scenario`` (the simulator and the full receiver) on one of the
stressed configurations below, with ``codebooks/paper-90-checked.yaml`` (for the dark lab: the same
codebook at t_p = 500 µs, ON 250 µs, and the simulator's ``fast`` sensor preset, as issue 14's
500 µs runs). Runs cycle through the configurations; seed = base + run index (unseen seeds: no
receiver setting was tuned on them). Per run it records the score (wrong_ok, phantom_ok, MAR) and,
for the edge-level channel model (``benchmarks/check_channel.py``), what the receiver's decoder saw
on every track against what the matched LED sent:

- a decoded group (one ``decode_edges`` call of a track) is matched to the LED nearest to the track
  at its first copy (within ``GATE_PX``; else it is clutter), and to that LED's transmitted copies
  that overlap it in time (± G);
- every transmitted pulse of those copies is *seen* when a received rising edge lies within t_p / 2
  of it (the residuals of its rising and falling edge are kept), else *lost*; received pulses that
  match no transmitted pulse are *extra* (their offset to the nearest transmitted rise and their ON
  time are kept); transmitted copies that no group overlaps are *missed* (a whole copy, not a pulse
  error);
- *timed* copies: decoded copies that passed every timing band (ok, or invalid only by the check or
  an unknown count), matched to one transmitted copy: their count errors per pulse are the rate at
  which pulse errors reach the check (the residual pulse error rate), and ``timed_undetected_copies``
  those among them that came out ok with a wrong count.

``--dense`` packs the schedule (issue 13's count of messages): readings every ``DENSE_PERIOD_S`` of the
configuration, offline slots half a period later, so the timeline's rule "the next transmission starts
at the last copy's end + G_T" (SPEC.md Sect. 4) makes transmissions back to back; the offline slots
carry predefined messages drawn from all of the codebook's (not only the paper's five), seeded by the
run's seed. A scored message is a scoring unit (``score.py``): one LED's message of a transmission in
modes 2 and 3, one transmission in mode 1 (all LEDs carry it).

The receiver is observed through two wrappers (``Receiver._emit`` and ``StreamDecoder.poll``) that
record and pass everything through unchanged.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
GATE_PX = 20.0
# the receiver's methods before ``_install_taps`` wrapped them (each run's taps wrap these, never the
# previous run's taps: wrapped in turn, a worker's k-th run went through k taps and kept every earlier
# run's log alive, ~0.2 GB a run: session 11's two workers reached 11-13 GB after ~65 runs each and
# were killed by the OOM killer)
_ORIGINAL: dict = {}


# --dense: the online period per configuration (s), about one packed transmission per slot
DENSE_PERIOD_S = {"dark-lab-tp500": 0.3, "dark-lab-tp500-mode2": 0.3, "uav-60m-mode3": 0.4, "uav-60m-mode2": 1.0,
                  "uav-yaw360-mode1": 1.0, "uav-yaw360-mode2": 1.0, "uav-yaw360-mode3": 0.4, "two-drones": 1.0}


def configs():
    from npulse.host.sim.scenarios import SCENARIOS
    from npulse.protocol.codebook import load_codebook

    cb = load_codebook(ROOT / "codebooks" / "paper-90-checked.yaml")
    fast = replace(cb, link=replace(cb.link, pulse_period_us=500, pulse_on_us=250))
    yaw = dict(yaw_rate_dps=360.0, drift_m=2.0)
    return {
        "dark-lab-tp500": (SCENARIOS["indoor-dark"], fast, "fast", 8.0),
        "dark-lab-tp500-mode2": (replace(SCENARIOS["indoor-dark"], name="indoor-dark-mode2", mode=2), fast, "fast", 8.0),
        "uav-60m-mode3": (replace(SCENARIOS["uav-mode3"], name="uav-mode3-60m", altitude_m=(60.0, 60.0)), cb, None, 9.0),
        "uav-yaw360-mode1": (replace(SCENARIOS["uav-mode1"], name="uav-mode1-yaw360", **yaw), cb, None, 9.0),
        "uav-yaw360-mode2": (replace(SCENARIOS["uav-mode2"], name="uav-mode2-yaw360", **yaw), cb, None, 9.0),
        "uav-yaw360-mode3": (replace(SCENARIOS["uav-mode3"], name="uav-mode3-yaw360", **yaw), cb, None, 9.0),
        "uav-60m-mode2": (replace(SCENARIOS["uav-mode2"], name="uav-mode2-60m", altitude_m=(60.0, 60.0)), cb, None, 9.0),
        # two drones in view: the checked framing (q = 29) with the transmitter-ID header (paper-90-drones)
        "two-drones": (SCENARIOS["uav-two-drones"], load_codebook(ROOT / "codebooks" / "paper-90-drones.yaml"), None,
                       30.0),
    }


def _install_taps(log: list):
    from npulse.host.receiver import receiver as rxmod
    from npulse.host.receiver import stream_decode

    last_edges: dict[int, np.ndarray] = {}
    poll0 = _ORIGINAL.setdefault("poll", stream_decode.StreamDecoder.poll)
    emit0 = _ORIGINAL.setdefault("emit", rxmod.Receiver._emit)

    def poll(self, now_us, final=False):
        edges = np.concatenate(self.parts) if self.parts else np.zeros(0, np.int64)
        out = poll0(self, now_us, final)
        if out:
            last_edges[id(self)] = edges
        return out

    def emit(self, tid, decoded, now):
        if decoded:
            dec = self.decoders.get(tid)
            edges = last_edges.pop(id(dec), None) if dec is not None else None
            copies = [c for _, cs in decoded for c in cs]
            t0 = copies[0].start_us if copies else decoded[0][0].start_us
            pos, _ = self._position(tid, t0)
            log.append({"track": tid, "t_us": int(t0), "pos": None if pos is None else [float(pos[0]), float(pos[1])],
                        "edges": [] if edges is None else edges.tolist(),
                        "copies": [{"start_us": c.start_us, "end_us": c.end_us, "counts": list(c.counts),
                                    "status": c.status, "reason": c.reason} for c in copies]})
        return emit0(self, tid, decoded, now)

    stream_decode.StreamDecoder.poll = poll
    rxmod.Receiver._emit = emit


def truth_pulses(cb, truth: dict):
    """Per LED: rising and falling edge times of every transmitted pulse, and its copy index."""
    from npulse.protocol import timeline

    per: dict[int, list] = {}
    for tr in truth["transmissions"]:
        for c in tr["copies"]:
            e, _, _ = timeline.copy_edges(cb, c["symbols"], int(c["start_us"]), truth.get("scheme", "dynamic"),
                                          drone=c.get("drone"))
            per.setdefault(int(c["led"]), []).append((int(c["start_us"]), int(c["end_us"]), e))
    return per


def pulse_stats(cb, truth: dict, log: list) -> dict:
    from npulse.host.evaluate import led_positions_from

    at = led_positions_from(truth)
    per = truth_pulses(cb, truth)
    L = cb.link
    seen = lost = extra = missed_copies = copies_sent = clutter_groups = clutter_pulses = 0
    timed_copies = timed_pulses = timed_structure = timed_lost = timed_gained = timed_wrong_copies = 0
    timed_undetected = 0
    undetected_detail: list[dict] = []
    rise_res, fall_res, extra_off, extra_on = [], [], [], []
    touched: set[tuple[int, int]] = set()
    copy_rows: dict[tuple[int, int], list[int]] = {}  # (led, start) -> [pulses, lost, extra]
    for g in log:
        e = np.asarray(g["edges"], dtype=np.int64)
        if e.size < 2 or g["pos"] is None:
            continue
        rises, falls = e[0::2], e[1::2]
        px = np.asarray(at(g["t_us"]), dtype=float).reshape(-1, 2)
        d_px = np.hypot(px[:, 0] - g["pos"][0], px[:, 1] - g["pos"][1])
        led = int(np.argmin(d_px))
        if d_px[led] > GATE_PX or led not in per:
            clutter_groups += 1
            clutter_pulses += int(rises.size)
            continue
        lo, hi = int(rises[0]) - L.G, int(e[-1]) + L.G
        sent = [(s, en, te) for (s, en, te) in per[led] if en >= lo and s <= hi]
        if not sent:
            clutter_groups += 1
            clutter_pulses += int(rises.size)
            continue
        for s, _, _ in sent:
            touched.add((led, s))
        te = np.concatenate([x[2] for x in sent])
        tr, tf = te[0::2], te[1::2]
        used = np.zeros(rises.size, dtype=bool)
        for k in range(tr.size):
            j = int(np.searchsorted(rises, tr[k]))
            best = None
            for jj in (j - 1, j):
                if 0 <= jj < rises.size and not used[jj] and abs(int(rises[jj]) - int(tr[k])) <= L.t_p // 2:
                    if best is None or abs(int(rises[jj]) - int(tr[k])) < abs(int(rises[best]) - int(tr[k])):
                        best = jj
            if best is None:
                lost += 1
                continue
            used[best] = True
            seen += 1
            rise_res.append(int(rises[best]) - int(tr[k]))
            if best < falls.size:
                fall_res.append(int(falls[best]) - int(tf[k]))
        # per transmitted copy: pulses, lost, extra pulses nearest to it (the channel draws copies whole)
        copy_of = np.concatenate([np.full(x[2].size // 2, i) for i, x in enumerate(sent)])
        lost_mask = np.ones(tr.size, dtype=bool)
        for k in range(tr.size):
            lost_mask[k] = not np.any(np.abs(rises - tr[k]) <= L.t_p // 2)
        near = [int(copy_of[int(np.argmin(np.abs(tr - rises[jj])))]) for jj in np.flatnonzero(~used)]
        for i, x in enumerate(sent):  # several tracks near one LED: the copy as its best track saw it
            row = [int(x[2].size // 2), int(lost_mask[copy_of == i].sum()), int(near.count(i))]
            key = (led, x[0])
            if key not in copy_rows or row[1] < copy_rows[key][1]:
                copy_rows[key] = row
        for jj in np.flatnonzero(~used):
            extra += 1
            k = int(np.argmin(np.abs(tr - rises[jj])))
            extra_off.append(int(rises[jj]) - int(tr[k]))
            if jj < falls.size:
                extra_on.append(int(falls[jj]) - int(rises[jj]))
        for c in g["copies"]:  # count errors the timing bands let through (reaching the check)
            timing_ok = c["status"] == "ok" or (c["status"] == "invalid" and all(
                "check" in r or "no symbol has" in r for r in (c.get("reason") or "?").split("; ")))
            if not timing_ok:
                continue
            match = [x for x in sent if abs(x[0] - c["start_us"]) <= 2 * L.t_p + 2 * L.jitter_us]
            if len(match) != 1:
                continue
            want = list(np.diff(np.flatnonzero(np.diff(match[0][2][0::2], prepend=-10**12) > L.t_p + L.jitter_us),
                                append=match[0][2][0::2].size))
            timed_copies += 1
            timed_pulses += int(sum(want))
            if len(c["counts"]) != len(want):
                timed_structure += 1
            else:
                d = np.asarray(c["counts"]) - np.asarray(want)
                timed_lost += int(-d[d < 0].sum())
                timed_gained += int(d[d > 0].sum())
                timed_wrong_copies += int(np.any(d != 0))
                if np.any(d != 0) and c["status"] == "ok":
                    timed_undetected += 1
                    undetected_detail.append({"led": led, "start_us": c["start_us"], "counts": c["counts"],
                                              "sent": [int(x) for x in want], "track": g["track"],
                                              "px_to_leds": [round(float(x), 1) for x in d_px]})
    for led, items in per.items():
        items_e = {(s, en): te.size // 2 for s, en, te in items}
        for s, en, _ in items:
            if en <= truth["duration_us"]:
                copies_sent += 1
                missed_copies += (led, s) not in touched
                if (led, s) not in touched:
                    copy_rows[(led, s)] = [int(items_e[(s, en)]), int(items_e[(s, en)]), 0]
    return {"pulses_seen": seen, "pulses_lost": lost, "pulses_extra": extra, "copies_sent": copies_sent,
            "copies_missed": missed_copies, "clutter_groups": clutter_groups, "clutter_pulses": clutter_pulses,
            "rise_residual_us": rise_res, "fall_residual_us": fall_res, "extra_offset_us": extra_off,
            "extra_on_us": extra_on, "timed_copies": timed_copies, "timed_pulses": timed_pulses,
            "timed_structure_errors": timed_structure, "timed_pulses_lost": timed_lost,
            "timed_pulses_gained": timed_gained, "timed_wrong_copies": timed_wrong_copies,
            "timed_undetected_copies": timed_undetected, "copy_rows": sorted(copy_rows.values()),
            "timed_undetected_detail": undetected_detail}


def densify(scn, cb, name: str, seed: int):
    """The configuration's scenario with a packed schedule and predefined messages drawn by ``seed``."""
    texts = [s.text for s in cb.symbols if s.kind == "message"]
    pick = np.random.default_rng([seed, 13]).integers(len(texts), size=1000)
    return replace(scn, online_period_s=DENSE_PERIOD_S[name], first_s=0.05, offline=tuple(texts[i] for i in pick))


def run_one(job: tuple) -> dict:
    name, seed, duration, dense = job
    from npulse.host import evaluate

    scn, cb, preset, dur = configs()[name]
    dur = duration or dur
    if dense:
        scn = densify(scn, cb, name, seed)
    log: list = []
    _install_taps(log)
    t0 = time.perf_counter()
    res = evaluate.run_scenario(scn, seed, dur, codebook=cb, sensor_preset=preset)
    sc = res.score
    ok_msgs = sum(1 for m in res.messages if m.status == "ok")
    try:
        stats = pulse_stats(cb, res.truth, log)
    except Exception as exc:  # keep the run's score: the pulse statistics are an add-on
        stats = {"pulse_stats_error": f"{type(exc).__name__}: {exc}"}
    return {"config": name, "scenario": scn.name, "seed": seed, "duration_s": dur, "t_p_us": cb.link.t_p,
            "dense": dense, "online_period_s": scn.online_period_s, "mode": scn.mode,
            "commit": _commit(), "host_load": round(__import__("os").getloadavg()[0], 1),
            "codebook": cb.name, "fingerprint": cb.fingerprint, "sensor_preset": preset,
            "messages_sent": sc.messages_sent, "messages_ok": sc.messages_ok, "mar": sc.mar,
            "ok_messages_out": ok_msgs, "wrong_ok": sc.wrong_ok, "phantom_ok": sc.phantom_ok,
            "lies": sc.lies, "per_drone": {str(k): v for k, v in sorted(sc.per_drone.items())},
            "sim_s": round(res.sim_s, 1), "decode_s": round(res.decode_s, 1),
            "wall_s": round(time.perf_counter() - t0, 1), **stats}


def _commit() -> str:
    import subprocess

    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=1313000, help="seed base: run i uses seed base + i")
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--configs", default=",".join(["dark-lab-tp500", "uav-60m-mode3", "uav-yaw360-mode1",
                                                   "uav-60m-mode2"]))
    ap.add_argument("--duration", type=float, default=None, help="seconds per run (default: per configuration)")
    ap.add_argument("--dense", action="store_true", help="packed schedules, all predefined messages (docstring)")
    ap.add_argument("-o", "--output", required=True, help="JSON lines, one run per line (appended)")
    a = ap.parse_args()
    names = a.configs.split(",")
    unknown = sorted(set(names) - set(configs()))
    if unknown:
        ap.error(f"unknown configuration(s) {', '.join(unknown)}; known: {', '.join(configs())}")
    jobs = [(names[i % len(names)], a.seeds + i, a.duration, a.dense) for i in range(a.runs)]
    with ProcessPoolExecutor(a.jobs) as pool, open(a.output, "a") as out:
        for r in pool.map(run_one, jobs):
            out.write(json.dumps(r) + "\n")
            out.flush()
            print(f"{r['config']} seed={r['seed']} sent={r['messages_sent']} ok={r['messages_ok']} "
                  f"wrong_ok={r['wrong_ok']} phantom_ok={r['phantom_ok']} seen={r.get('pulses_seen')} "
                  f"lost={r.get('pulses_lost')} extra={r.get('pulses_extra')} wall={r['wall_s']} s"
                  + (f" per_drone={r['per_drone']}" if r["per_drone"] else ""), flush=True)


if __name__ == "__main__":
    main()
