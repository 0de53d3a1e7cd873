"""Wall-clock pacing of a replayed log (the bridge's ``--mavlink FILE`` sources without ``--fast``)."""

from __future__ import annotations

import time
from typing import Callable


class ReplayPacer:
    """Log time ``t`` (s) is due at wall time ``wall_first + (t - t_first) / speed``, where
    ``(t_first, wall_first)`` are the first paced item's log time and the clock at that moment."""

    def __init__(self, speed: float, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        self.speed = speed
        self.clock = clock
        self.sleep = sleep
        self.t_first: float | None = None
        self.wall_first: float | None = None

    def wait(self, t: float, deadline: float) -> bool:
        """Sleep until log time ``t`` is due and return True; when it falls due only after ``deadline``
        (a wall time of ``clock``), sleep until the deadline instead and return False: the caller
        holds the item for its next poll."""
        if self.t_first is None:
            self.t_first, self.wall_first = t, self.clock()
        due = self.wall_first + (t - self.t_first) / self.speed
        wait = due - self.clock()
        if wait > 0:
            if due > deadline:
                self.sleep(max(0.0, min(wait, deadline - self.clock())))
                return False
            self.sleep(wait)
        return True
