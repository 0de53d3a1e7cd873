"""``--sim OUT``: the LED timeline of what the bridge sent, for the simulator and the receiver.

OUT is a directory; it gets
- ``timeline.csv``: ``led,t_us,level`` (the protocol's timeline model, SPEC.md Sect. 4);
- ``sent.json``: what was sent, with the source values (``npulse_bridge_sim: 1``):
  ``{codebook, fingerprint, scheme, mode, period_s, source, t0_s, counters, transmissions: [...]}``
  where each transmission has ``index, slot, time_s`` (stream time of its slot), ``requested_us``
  (slot time after the first slot), ``start_us``/``end_us`` (on the timeline: start, end of its
  last copy), ``kind`` (value1 | value2 | predefined), ``sensor``, ``text``, ``event``, ``label``,
  ``per_led`` (symbol names) and ``values``: ``[{sensor, axis, channel, name, value, sent, expected,
  msg, time_s}]`` (value: SI as read; sent: the float32 on the wire; expected: what a decoder returns,
  float5 of ``sent``; name: the ground side's NAMED_VALUE_FLOAT name).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from npulse.host.ground.names import value_name
from npulse.protocol.codebook import Codebook
from npulse.protocol.timeline import Timeline, build_timeline

from .encode import expected_value, transmission_for
from .fields import channel_label
from .schedule import Planned

TIMELINE_NAME = "timeline.csv"
SENT_NAME = "sent.json"


def plan_timeline(cb: Codebook, planned: list[Planned], scheme: str = "dynamic") -> tuple[Timeline, float | None]:
    """The timeline of the planned slots; slot k starts at (its time - the first slot's) or later."""
    t0 = planned[0].time_s if planned else None
    trs = [transmission_for(cb, p, int(round((p.time_s - t0) * 1e6))) for p in planned]
    return build_timeline(cb, trs, scheme), t0


def sent_record(cb: Codebook, planned: list[Planned], tl: Timeline, t0: float | None) -> list[dict]:
    ends: dict[int, int] = {}
    for c in tl.copies:
        ends[c.transmission] = max(ends.get(c.transmission, 0), c.end_us)
    out = []
    for i, (p, tr) in enumerate(zip(planned, tl.transmissions)):
        out.append({
            "index": i, "slot": p.slot, "time_s": p.time_s, "requested_us": tr.start_us,
            "start_us": tl.transmission_starts[i], "end_us": ends.get(i), "kind": p.kind, "mode": tr.mode,
            "sensor": p.sensor, "text": p.text, "event": p.event, "label": tr.label,
            "per_led": [list(m) for m in tr.per_led],
            "values": [{"sensor": v.sensor, "axis": v.axis, "channel": channel_label(cb, v.sensor, v.axis),
                        "name": value_name(cb, v.sensor, v.axis), "value": v.value, "sent": v.sent,
                        "expected": expected_value(v.value), "msg": v.msg, "time_s": v.time_s} for v in p.values],
        })
    return out


def write_sim(out_dir: str | os.PathLike, cb: Codebook, planned: list[Planned], scheme: str = "dynamic",
              meta: dict | None = None) -> tuple[Path, Path, Timeline]:
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    tl, t0 = plan_timeline(cb, planned, scheme)
    csv_path, json_path = d / TIMELINE_NAME, d / SENT_NAME
    tl.to_csv(csv_path)
    doc = {"npulse_bridge_sim": 1, "codebook": cb.name, "fingerprint": cb.fingerprint, "scheme": scheme,
           **(meta or {}), "t0_s": t0, "timeline": TIMELINE_NAME,
           "edges": int(sum(len(e) for e in tl.edges)), "duration_us": int(max(0, tl.end_us - cb.link.G_T)),
           "transmissions": sent_record(cb, planned, tl, t0)}
    tmp = json_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n")
    os.replace(tmp, json_path)
    return csv_path, json_path, tl
