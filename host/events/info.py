"""Summary of an event file (what ``npulse info`` prints), computed in one streaming pass.

Fields: format, geometry (and where it came from), event count, first/last and min/max t (µs),
duration = (max t - min t) in s, rate = events / duration (events/s; None for a zero duration),
polarity balance (ON fraction), events out of time order (t below the previous event's t, kept),
and the reader's skipped and anomaly counts (see meta.py).
"""

from __future__ import annotations

import numpy as np

from .open import iter_events
from .stream import DEFAULT_CHUNK_EVENTS


def summarize(path, fmt: str | None = None, strict: bool = False,
              chunk_events: int = DEFAULT_CHUNK_EVENTS) -> dict:
    """Stream ``path`` once and return its summary (a JSON-serialisable dict)."""
    n = n_on = out_of_order = 0
    t_first = t_last = t_min = t_max = None
    with iter_events(path, chunk_events=chunk_events, fmt=fmt, strict=strict) as stream:
        for c in stream:
            t = c["t"]
            n += len(c)
            n_on += int(np.count_nonzero(c["p"]))
            lo, hi = int(t.min()), int(t.max())
            if t_first is None:
                t_first, t_min, t_max = int(t[0]), lo, hi
            else:
                out_of_order += int(t[0] < t_last)
                t_min, t_max = min(t_min, lo), max(t_max, hi)
            out_of_order += int(np.count_nonzero(t[1:] < t[:-1]))
            t_last = int(t[-1])
        meta = stream.meta
    duration = (t_max - t_min) / 1e6 if n else 0.0
    return {
        "path": meta["path"],
        "format": meta["format"],
        "format_name": meta["format_name"],
        "geometry": meta["geometry"],
        "geometry_source": meta["geometry_source"],
        "events": n,
        "t_first_us": t_first,
        "t_last_us": t_last,
        "t_min_us": t_min,
        "t_max_us": t_max,
        "duration_s": duration,
        "rate_ev_per_s": (n / duration) if duration > 0 else None,
        "on_events": n_on,
        "off_events": n - n_on,
        "on_fraction": (n_on / n) if n else None,
        "out_of_order": out_of_order,
        "skipped": dict(meta["skipped"]),
        "anomalies": dict(meta["anomalies"]),
        "first_anomaly_offset": meta["first_anomaly_offset"],
        "first_out_of_geometry": meta.get("first_out_of_geometry"),
    }


def _counts(d: dict) -> str:
    items = [f"{k}={v:,}" for k, v in d.items() if v]
    return ", ".join(items) if items else "none"


def format_summary(s: dict) -> str:
    """Human-readable lines for a summary dict."""
    geo = s["geometry"]
    geo_s = f"{geo[0]}x{geo[1]} ({s['geometry_source']})" if geo else "unknown"
    lines = [
        f"file:         {s['path']}",
        f"format:       {s['format']} ({s['format_name']})",
        f"geometry:     {geo_s}",
        f"events:       {s['events']:,}",
    ]
    if s["events"]:
        lines += [
            f"time:         {s['t_min_us']:,} .. {s['t_max_us']:,} us",
            f"duration:     {s['duration_s']:.6f} s",
            "rate:         " + (f"{s['rate_ev_per_s']:,.0f} events/s" if s["rate_ev_per_s"]
                                 else "n/a (zero duration)"),
            f"polarity:     {100 * s['on_fraction']:.1f} % ON ({s['on_events']:,} ON, "
            f"{s['off_events']:,} OFF)",
            f"out of order: {s['out_of_order']:,}",
        ]
    lines.append(f"skipped:      {_counts(s['skipped'])}")
    anom = _counts(s["anomalies"])
    if s["first_anomaly_offset"] is not None:
        anom += f" (first at byte {s['first_anomaly_offset']:,})"
    f = s.get("first_out_of_geometry")
    if f is not None:
        anom += f"; first event outside the geometry: #{f['event']:,} at ({f['x']}, {f['y']})"
    lines.append(f"anomalies:    {anom}")
    return "\n".join(lines)
