"""Classify every lost LED message of simulated runs by cause (issue 12: mode 2 near props).

Two steps, so one simulation serves many decodes (a near-props run is 20-120 M events, minutes to make):

    python tools/classify_lost.py simulate uav-mode2-near-props 2 1030 1031 ... [--cache DIR]
    python tools/classify_lost.py classify uav-mode2-near-props 2 1030 1031 ... [--cache DIR] [--json OUT] [--tree DIR]

``simulate`` saves each run's events (``EVENT_DTYPE``, ``.ev.npy``) and truth (``.truth.json``) under
``--cache`` (default /tmp/npulse-classify). ``classify`` decodes them with this tree's receiver in 10 ms
chunks (as ``npulse eval``), scores them as ``evaluate.run_scenario`` does, and puts each lost LED message
(scored unit not ok) in ONE class, the first that applies, from the truth (the LED's true edges and image
position), the tracks within 8 px of the LED during its copies (position history) and the edges the
decoder got from each (after the dark gate):

- ``no_track``: some copy has no track within 8 px of the LED at its middle.
- ``split``: the LED's true rises went mostly to more than one track (each of two tracks holds at least
  a quarter of the rises found).
- ``few_rises``: the LED's main track (the one holding most of its true rises) holds fewer than half of
  them: tracks near the LED, but its edges reached none of their decoders for most of the message.
- ``stray_code_dark``: on the LED's main track (the one holding most of its rises) an extra rise (no true
  rise within 0.6 ms) inside a copy, t_off ± 2J after the decoder's fall before it: a stray pulse glued to a
  copy's pulse on a code dark (the class README "Modes 2 / body near props" left open).
- ``stray_inside``: an extra rise inside a copy elsewhere.
- ``stray_gap``: an extra rise between copies of the transmission or within 35 ms before copy 1.
- ``missing``: a true rise with no rise of the main track within 0.6 ms (pulses lost).
- ``other``: the edges match the truth; the loss is in the decode or the vote.

A class is evidence, not a diagnosis: the script prints every lost unit's details (tracks, distances,
extra / missing rises, messages) for a reader to check. Seeds and scenario are printed in every line.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import defaultdict

import numpy as np

CLASSES = ("no_track", "split", "few_rises", "stray_code_dark", "stray_inside", "stray_gap", "missing", "other")
MATCH_US = 600  # a decoder rise within this of a true rise is that rise (well under t_p = 2 ms)
NEAR_PX = 8.0


def simulate(name: str, seed: int, dur: float, cache: str) -> str:
    from npulse.host.sim.engine import World
    from npulse.protocol.generated import Paper90Codec

    out = f"{cache}/{name}_{seed}_{dur:g}"
    if os.path.exists(out + ".truth.json"):
        return out
    os.makedirs(cache, exist_ok=True)
    t0 = time.time()
    w = World(name, int(seed), float(dur), codebook=Paper90Codec.codebook())
    ev = np.concatenate(list(w.iter_events()))
    np.save(out + ".ev.npy", ev)
    tr = w.truth()
    tr["_truth0"] = {"camera": w.cam.to_dict(), "scheme": w.scn.scheme, "leds": {"count": w.P}}
    with open(out + ".truth.json", "w") as fh:
        json.dump(tr, fh, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))
    print(f"simulated {name} {seed}: {ev.size} events, {time.time() - t0:.0f} s", file=sys.stderr)
    return out


class Hooks:
    """Records, per track id, the edges its decoder got and the tracks themselves (wraps, not edits)."""

    def __init__(self):
        from npulse.host.receiver import Receiver
        from npulse.host.receiver.stream_decode import StreamDecoder

        self.edges = defaultdict(list)
        self.tracks = {}
        hooks = self
        orig_row, orig_add, orig_compact = Receiver._row, StreamDecoder.add, Receiver._compact

        def _row(rx, tid, observed_from=None):
            r = orig_row(rx, tid, observed_from)
            rx.decoders[tid]._tid = tid
            return r

        def _add(dec, times, levels=None, *more):
            if times.size and levels is not None:
                hooks.edges[getattr(dec, "_tid", -1)].extend(zip(times.tolist(), levels.tolist()))
            return orig_add(dec, times, levels, *more)

        def _compact(rx):
            hooks.tracks.update(rx.track_obj)
            return orig_compact(rx)

        Receiver._row, StreamDecoder.add, Receiver._compact = _row, _add, _compact

    def reset(self):
        self.edges.clear()
        self.tracks.clear()


def decode(base: str, hooks: Hooks):
    from npulse.host.evaluate import cut_copies, led_positions_from, receiver_config, truth_copies
    from npulse.host.receiver import Receiver
    from npulse.host.receiver.score import score
    from npulse.protocol.generated import Paper90Codec

    hooks.reset()
    ev = np.load(base + ".ev.npy", mmap_mode="r")
    truth = json.load(open(base + ".truth.json"))
    rx = Receiver(Paper90Codec.codebook(), receiver_config(truth["_truth0"]))
    msgs = []
    t = ev["t"]
    cuts = np.searchsorted(t, np.arange(0, int(t[-1]) + 10000, 10000))
    for a, b in zip(cuts[:-1], cuts[1:]):
        if b > a:
            msgs += rx.feed(np.array(ev[a:b]))
    msgs += rx.flush()
    hooks.tracks.update(rx.track_obj)
    copies, modes = truth_copies(truth)
    cut, cut_modes = cut_copies(truth)
    sc = score(copies, {**modes, **cut_modes}, msgs, led_positions_from(truth), unscored=cut)
    return msgs, truth, sc, copies, led_positions_from(truth)


def _pos(tr, t_us):
    hs = [h for h in tr.history if h[0] <= t_us]
    if not tr.history:
        return (tr.x, tr.y) if tr.born_us <= t_us else None
    return (hs[-1][1], hs[-1][2]) if hs else None


def classify_unit(cs, led, truth, hooks, at, link, msgs) -> tuple[str, list[str]]:
    """(class, detail lines) of one lost unit: ``cs`` its true copies in order."""
    t_a, t_b = cs[0].start_us, cs[-1].end_us
    te = np.asarray(truth["led_edges_us"][led], dtype=np.int64)
    tw = te[(te >= t_a - 2000) & (te <= t_b + 3000)]
    rises = tw[0::2]
    lines = []
    near_any = [False] * len(cs)
    per_track = {}
    for tid, tr in sorted(hooks.tracks.items()):
        dists = []
        for j, c in enumerate(cs):
            p = _pos(tr, (c.start_us + c.end_us) // 2)
            if p is None or tr.born_us > c.end_us:
                dists.append(None)
                continue
            q = at(c.start_us)[led]
            d = float(np.hypot(p[0] - q[0], p[1] - q[1]))
            dists.append(round(d, 1))
            if d <= NEAR_PX:
                near_any[j] = True
        e = np.asarray([x for x in hooks.edges.get(tid, []) if t_a - 35000 <= x[0] <= t_b + 35000], dtype=np.int64)
        r = e[e[:, 1] == 1, 0] if e.size else np.zeros(0, np.int64)
        found = int(sum(1 for x in rises if r.size and np.min(np.abs(r - x)) <= MATCH_US))
        if any(d is not None and d <= NEAR_PX for d in dists):
            per_track[tid] = (found, dists, e)
    if not all(near_any):
        cls = "no_track"
    else:
        cls = None
    ranked = sorted(per_track.items(), key=lambda kv: -kv[1][0])
    total = sum(v[0] for v in per_track.values())
    if cls is None and len(ranked) > 1 and total and ranked[1][1][0] >= max(1, total // 4):
        cls = "split"
    if not ranked:
        return "no_track", [f"   no track near, {len(rises)} true rises"]
    main_tid, (found, dists, e) = ranked[0]
    r = e[e[:, 1] == 1, 0] if e.size else np.zeros(0, np.int64)
    f = e[e[:, 1] == 0, 0] if e.size else np.zeros(0, np.int64)
    J2 = 2 * link.jitter_us
    extra_code, extra_in, extra_gap = [], [], []
    for x in r:
        if rises.size and np.min(np.abs(rises - x)) <= MATCH_US:
            continue
        inside = any(c.start_us - MATCH_US <= x <= c.end_us for c in cs)
        if inside:
            fb = f[f < x]
            if fb.size and abs(int(x - fb[-1]) - link.t_off) <= J2:
                extra_code.append(int(x))
            else:
                extra_in.append(int(x))
        elif t_a - 35000 <= x <= t_b:
            extra_gap.append(int(x))
    missing = [int(x) for x in rises if not r.size or np.min(np.abs(r - x)) > MATCH_US]
    falls = tw[1::2]
    extra_f = [int(x) for x in f if t_a - MATCH_US <= x <= t_b and (not falls.size or np.min(np.abs(falls - x)) > MATCH_US)]
    off = [int(np.min(np.abs(r - x))) for x in rises if r.size] + [int(np.min(np.abs(f - x))) for x in falls if f.size]
    if cls is None and 2 * found < len(rises):
        cls = "few_rises"
    if cls is None:
        cls = ("stray_code_dark" if extra_code else "stray_inside" if extra_in else "stray_gap" if extra_gap
               else "missing" if missing else "other")
    for tid, (fd, ds, _) in ranked:
        lines.append(f"   track {tid} born {hooks.tracks[tid].born_us / 1e3:.1f} ms, dist@copies {ds}, "
                     f"true rises found {fd}/{len(rises)}")
    ms = lambda v: [round(x / 1e3, 2) for x in v]  # noqa: E731
    lines.append(f"   main track {main_tid}: extra rises on a code dark {ms(extra_code)}, elsewhere in a copy "
                 f"{ms(extra_in)}, in a gap {ms(extra_gap)}; missing {ms(missing)}; extra falls in the copies {ms(extra_f)}; "
                 f"largest edge offset {max(off) if off else None} us")
    for m in msgs:
        if m.track in per_track and m.start_us <= t_b + 3000 and m.end_us >= t_a - 3000:
            lines.append(f"   msg track {m.track} {m.start_us / 1e3:.1f}-{m.end_us / 1e3:.1f} {m.status} "
                         f"agree {m.agree}/{m.copies} {' '.join(map(str, m.symbols))} copies {m.copy_symbols}")
    return cls, lines


def classify(name: str, seed: int, dur: float, cache: str, hooks: Hooks) -> dict:
    from npulse.protocol.generated import Paper90Codec

    link = Paper90Codec.codebook().link
    base = f"{cache}/{name}_{seed}_{dur:g}"
    t0 = time.time()
    msgs, truth, sc, copies, at = decode(base, hooks)
    units = defaultdict(list)
    for c in copies:
        units[(c.transmission, c.led)].append(c)
    counts = dict.fromkeys(CLASSES, 0)
    print(f"== {name} {seed} {dur:g} s: SAR {sc.sar:.2f} MAR {sc.mar:.2f} ok {sc.messages_ok}/{sc.messages_sent} "
          f"wrong_ok {sc.wrong_ok} phantom_ok {sc.phantom_ok} ({time.time() - t0:.0f} s)")
    for lie in sc.lies:
        print("  LIE", lie)
    for d in sc.details:
        if d["ok"] or len(d["unit"]) < 2:
            continue
        key = tuple(d["unit"])
        cs = sorted(units[key], key=lambda c: c.copy)
        led = key[1]
        cls, lines = classify_unit(cs, led, truth, hooks, at, link, msgs)
        counts[cls] += 1
        blade = (truth["leds"].get("blade_px") or [None] * (led + 1))[led]
        print(f"-- {name} {seed} lost tx {key[0]} LED {led} {' '.join(map(str, cs[0].symbols))}: {cls}; copies "
              + ", ".join(f"{c.start_us / 1e3:.1f}-{c.end_us / 1e3:.1f}" for c in cs) + f" ms; blade px {blade}")
        for ln in lines:
            print(ln)
    return {"scenario": name, "seed": seed, "duration_s": dur, "sar": sc.sar, "mar": sc.mar,
            "ok": sc.messages_ok, "sent": sc.messages_sent, "wrong_ok": sc.wrong_ok, "phantom_ok": sc.phantom_ok,
            "lost": counts}


def _use_tree(tree: str) -> None:
    """Point the editable install's finder (this worktree's .venv) at another source tree."""
    import __editable___npulse_0_1_0_finder as f  # the setuptools editable finder of ``pip install -e``

    root = os.path.dirname(f.MAPPING["npulse.host"])
    f.MAPPING = {k: v.replace(root, tree) for k, v in f.MAPPING.items()}
    f.NAMESPACES = {k: [x.replace(root, tree) for x in v] for k, v in f.NAMESPACES.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("step", choices=("simulate", "classify"))
    ap.add_argument("scenario")
    ap.add_argument("duration", type=float)
    ap.add_argument("seeds", type=int, nargs="+")
    ap.add_argument("--cache", default="/tmp/npulse-classify")
    ap.add_argument("--tree", help="classify with the npulse of this source tree (e.g. `git archive main` unpacked), "
                    "not this one's: base against branch on the same saved events")
    ap.add_argument("--json", help="classify: append one JSON line per run to this file")
    a = ap.parse_args(argv)
    if a.step == "simulate":
        for s in a.seeds:
            simulate(a.scenario, s, a.duration, a.cache)
        return 0
    if a.tree:
        _use_tree(a.tree)
    hooks = Hooks()
    total = dict.fromkeys(CLASSES, 0)
    for s in a.seeds:
        res = classify(a.scenario, s, a.duration, a.cache, hooks)
        for k, v in res["lost"].items():
            total[k] += v
        if a.json:
            with open(a.json, "a") as fh:
                fh.write(json.dumps(res) + "\n")
    print("== lost LED messages by class:", {k: v for k, v in total.items() if v})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
