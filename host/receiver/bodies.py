"""Bodies: which tracks are LEDs of one drone, so that the mode-1 vote across LEDs never mixes drones.

Rule (SPEC.md, Sect. 1, "Receiver: bodies"). Two per-LED messages may be voted together only when
they are *compatible*:

- **ID**: they do not name different drones (``Message.drone``, from the transmitter-ID header);
- **layout**: their tracks are at most ``body_px`` apart in the image (one body's LEDs lie within its
  layout's extent; px at the messages' positions);
- **synchrony**: the LEDs of one body start their copies together (SPEC.md, Sect. 4: all LEDs run from
  the common transmission start), so some copy start of one lies within ``sync_us`` of some copy
  start of the other;
- **rigid motion**: over the span the two messages share, their tracks moved alike (displacements
  differing by at most ``motion_px``; skipped when the motion is unknown).

A body is a set of mutually compatible messages (complete linkage: every pair compatible), grown
greedily in (start time, track id) order, so one incompatible pair always splits them; the vote runs
per body. Units: px, µs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

from .message import Message

Motion = Callable[[int, int, int], "tuple[float, float] | None"]  # (track, t0, t1) -> displacement px


@dataclass(frozen=True)
class BodyConfig:
    body_px: float = 400.0  # largest image distance of two LEDs of one body (a 56 cm kite at 5 m: ~370 px)
    sync_us: int = 1200  # copies of one body's LEDs start within this of each other (4 J for paper-90)
    motion_px: float = 25.0  # largest difference of two LEDs' displacements over a message (rotation, noise)


def _synced(a: Message, b: Message, sync_us: int) -> bool:
    sa = a.copy_starts or (a.start_us,)
    sb = b.copy_starts or (b.start_us,)
    return any(abs(x - y) <= sync_us for x in sa for y in sb)


def compatible(a: Message, b: Message, cfg: BodyConfig, motion: Motion | None = None) -> bool:
    """Whether per-LED messages ``a`` and ``b`` may belong to one body (module doc)."""
    if a.drone is not None and b.drone is not None and a.drone != b.drone:
        return False
    if a.position is not None and b.position is not None:
        dx, dy = a.position[0] - b.position[0], a.position[1] - b.position[1]
        if dx * dx + dy * dy > cfg.body_px ** 2:
            return False
    if not _synced(a, b, cfg.sync_us):
        return False
    if motion is not None and a.track is not None and b.track is not None:
        t0, t1 = max(a.start_us, b.start_us), min(a.end_us, b.end_us)
        if t1 > t0:
            ma, mb = motion(a.track, t0, t1), motion(b.track, t0, t1)
            if ma is not None and mb is not None:
                if (ma[0] - mb[0]) ** 2 + (ma[1] - mb[1]) ** 2 > cfg.motion_px ** 2:
                    return False
    return True


def group_bodies(msgs: Sequence[Message], cfg: BodyConfig, motion: Motion | None = None) -> list[list[Message]]:
    """Split ``msgs`` into bodies: every pair in a body is ``compatible``. Deterministic: messages
    in (start_us, track) order, each joins the first body whose members it is compatible with all."""
    bodies: list[list[Message]] = []
    for m in sorted(msgs, key=lambda m: (m.start_us, m.track if m.track is not None else -1)):
        for body in bodies:
            if all(compatible(m, o, cfg, motion) for o in body):
                body.append(m)
                break
        else:
            bodies.append([m])
    return bodies


def body_drone(body: Sequence[Message]) -> int | None:
    """The drone a body's messages name (they never name two: ``compatible``); None if none does."""
    ids = {m.drone for m in body if m.drone is not None}
    return next(iter(ids)) if len(ids) == 1 else None
