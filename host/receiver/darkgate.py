"""A dark LED's track does not turn clutter edges into pulses (issue 12).

While a track is not locked (no good pulse within ``lock_us``: its LED is dark, or it is clutter so
far) the edges its pixels make are not its LED's until they show the LED's own timing: a **good
pulse**, a rise and a fall both found from bursts (not inserted for a missed burst, ``INSERTED``)
``t_on`` ± ``good_us`` apart — the same evidence that locks a track (host/receiver/pulses.py). So
the gate of a track not locked at the start of a step is closed: its edges are dropped (counted)
until a good pulse, which opens the gate and passes with every edge after it; the gate closes again
at the first step that starts with the track unlocked. The gate closes between pulses: a rise it passed
whose fall would come after it closed is taken back from the decoder (half a pulse held would put
every later pulse out of phase; uav-mode3 seed 3000 lost LED 3's message at 4.7 s on a track whose
decoder held an odd edge count from 1.99 s on). A blade next to a dark LED makes single edges
(an OFF burst as it enters, an ON burst as it leaves, blade passes apart) and pulses whose rise was
inserted, never a good pulse, so it adds nothing in front of the LED's first copy; a LED's copy
begins with a good pulse (every pulse of the N-pulse code lasts ``t_on``).

Only for timings whose every pulse lasts ``t_on`` (dynamic and fixed N-pulse). The ASCII baseline
keys bits of ``t_p``: its ON runs last 1 to 8 ``t_p``, never ``t_on``, so no ASCII pulse is a good
pulse and the gate would pass only what clutter opened it with (uav-mode2-ascii seed 0: SAR 69.6 %
-> 24.6 %, every copy shifted onto stray edges); the receiver makes no gate for ``scheme="ascii"``.
"""

from __future__ import annotations

import numpy as np

INSERTED = 2  # added to an edge's level when the pulse stage inserted it for a missed burst


class DarkGate:
    def __init__(self, t_on: int, good_us: int):
        self.t_on, self.good_us = int(t_on), int(good_us)
        self.open: dict[int, bool] = {}  # track id -> gate open
        self.rise: dict[int, int | None] = {}  # track id -> the last rise from a burst while closed
        self.dropped = 0  # edges dropped while closed

    def step(self, tid: int, locked: bool) -> bool:
        """At the start of a step: the gate of a track not locked closes; returns whether it closed
        now (the caller then takes back a rise the gate passed whose fall it would drop:
        ``StreamDecoder.take_back_rise``, counted in ``dropped``)."""
        if not locked and self.open.get(tid, False):
            self.open[tid] = False
            self.rise[tid] = None
            return True
        return False

    def admit(self, tid: int, times: np.ndarray, levels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The edges of track ``tid`` (in time order, ``levels`` with the ``INSERTED`` flag) that
        reach its decoder, levels without the flag."""
        plain = (levels & 1).astype(np.int8)
        if self.open.get(tid, False):
            return times, plain
        rise = self.rise.get(tid)
        for i in range(times.size):
            lev, t = int(levels[i]), int(times[i])
            if lev == 1:
                rise = t
            elif lev == 0 and rise is not None and abs(t - rise - self.t_on) <= self.good_us:
                self.open[tid] = True
                self.rise[tid] = None
                if i == 0:  # its rise came in an earlier step (counted as dropped then)
                    self.dropped -= 1
                    return (np.concatenate(([rise], times)).astype(times.dtype),
                            np.concatenate(([1], plain)).astype(np.int8))
                self.dropped += i - 1  # the good pulse's rise is the edge before its fall
                return times[i - 1:], plain[i - 1:]
            else:
                rise = None
        self.rise[tid] = rise
        self.dropped += int(times.size)
        return times[:0], plain[:0]

    def forget(self, keep: set[int]) -> None:
        self.open = {k: v for k, v in self.open.items() if k in keep}
        self.rise = {k: v for k, v in self.rise.items() if k in keep}
