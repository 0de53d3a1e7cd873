"""Event statistics for comparing simulated clutter with real recordings (host/sim/README.md,
"Checked against real recordings").

``event_stats(ev)`` summarises an EVENT_DTYPE array with numbers that do not depend on the scene's
size or length: the share of ON events; per active pixel (>= 1 event) the event rate; the per-pixel
inter-event intervals (ISI: time between consecutive events of one pixel, any polarity, and between
same-polarity events) as percentiles; bursts (a pixel's events closer than ``burst_gap_us`` to the
previous one belong to one burst): events per burst and the share of bursts that hold both
polarities. ``python -m npulse.host.sim.evstats FILE [--format evt2]`` prints them as JSON;
``--sim SCENARIO:SEED:SECONDS`` simulates instead and prints them per source (led, noise, props,
frame) and for all events.
"""

from __future__ import annotations

import json
import sys

import numpy as np

PCTS = (1, 5, 25, 50, 75, 95)


def _pct(a: np.ndarray) -> dict:
    if not a.size:
        return {}
    return {f"p{p}": round(float(v), 1) for p, v in zip(PCTS, np.percentile(a, PCTS))}


def event_stats(ev: np.ndarray, burst_gap_us: float = 1000.0) -> dict:
    """The statistics of events ``ev`` (any order; sorted here by pixel, then time)."""
    n = int(ev.size)
    if n < 2:
        return {"events": n}
    span_s = max(1e-6, float(ev["t"].max() - ev["t"].min()) * 1e-6)
    key = ev["y"].astype(np.int64) * 65536 + ev["x"].astype(np.int64)
    order = np.lexsort((ev["t"], key))
    k, t, p = key[order], ev["t"][order].astype(np.int64), ev["p"][order].astype(np.int8)
    same = k[1:] == k[:-1]
    isi = (t[1:] - t[:-1])[same]
    # same-polarity ISI: consecutive events of one pixel and polarity (sort by polarity too)
    o2 = np.lexsort((t, p, k))
    k2, t2, p2 = k[o2], t[o2], p[o2]
    s2 = (k2[1:] == k2[:-1]) & (p2[1:] == p2[:-1])
    isi_pol = (t2[1:] - t2[:-1])[s2]
    _, counts = np.unique(k, return_counts=True)
    new_burst = np.ones(n, bool)
    new_burst[1:] = ~(same & ((t[1:] - t[:-1]) < burst_gap_us))
    bid = np.cumsum(new_burst) - 1
    b_n = np.bincount(bid)
    b_on = np.bincount(bid, weights=(p == 1).astype(float))
    both = float(np.mean((b_on > 0) & (b_on < b_n)))
    return {
        "events": n, "span_s": round(span_s, 4), "on_share": round(float(np.mean(p == 1)), 4),
        "active_pixels": int(counts.size),
        "rate_per_active_pixel_hz": _pct(counts / span_s),
        "isi_us": _pct(isi), "isi_same_polarity_us": _pct(isi_pol),
        "min_isi_us": int(isi.min()) if isi.size else None,
        "burst_gap_us": burst_gap_us, "events_per_burst": _pct(b_n.astype(float)),
        "mean_events_per_burst": round(float(b_n.mean()), 2), "bursts_with_both_polarities": round(both, 4),
    }


def main(argv=None) -> int:
    import argparse

    from npulse.host.events.open import read_events

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file", nargs="?")
    ap.add_argument("--format", default=None)
    ap.add_argument("--sim", metavar="SCENARIO:SEED:SECONDS")
    ap.add_argument("--burst-gap-us", type=float, default=1000.0)
    a = ap.parse_args(argv)
    if a.sim:
        from .engine import SOURCES, World

        name, seed, dur = a.sim.rsplit(":", 2)
        w = World(name, int(seed), float(dur))
        parts = list(w.iter_events(with_source=True))
        ev = np.concatenate([e for e, _ in parts])
        src = np.concatenate([q for _, q in parts])
        out = {"sim": a.sim, "sensor": {k: w.sp.to_dict()[k] for k in ("theta_on", "theta_off", "refractory_us")},
               "all": event_stats(ev, a.burst_gap_us)}
        for i, sname in enumerate(SOURCES):
            if np.any(src == i):
                out[sname] = event_stats(ev[src == i], a.burst_gap_us)
        print(json.dumps(out))
        return 0
    if not a.file:
        ap.error("give an event file or --sim SCENARIO:SEED:SECONDS")
    ev, _ = read_events(a.file, fmt=a.format)
    print(json.dumps(event_stats(ev, a.burst_gap_us)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
