"""Ghosts: not-ok messages on tracks that have not carried an ok message — counted, not printed.

Rule (issue 12 item 3): a message whose status is not ``ok`` (``invalid``, ``incomplete``, ...) is a
*ghost* when none of its tracks (``track`` for a LED message, ``tracks`` for a mode-1 vote) has carried
an ``ok`` message up to the moment it is emitted. Output is streamed (live sources too), so the
decision is made then and never revised; ``on_tracks_later_ok`` counts the ghosts whose track did carry
an ok message afterwards, so nothing is hidden silently. Every not-ok message on a track that has
carried an ok message is printed as before. ``npulse decode --all`` prints ghosts too.
"""

from __future__ import annotations

from collections import Counter


class GhostFilter:
    """``keep(m)`` -> whether to print message ``m``; ``summary()`` -> the counts for the summary line."""

    def __init__(self, show_all: bool = False):
        self.show_all = show_all
        self.reset()

    def reset(self) -> None:
        """Forget every track and count (a new file: its own tracks)."""
        self.ok_tracks: set[int] = set()
        self.ghost_tracks: Counter[int] = Counter()  # track -> ghosts hidden on it
        self.by_status: Counter[str] = Counter()
        self.later_ok = 0

    @staticmethod
    def _tracks(m) -> tuple[int, ...]:
        ts = tuple(m.tracks) if m.tracks else ()
        return ts + ((m.track,) if m.track is not None and m.track not in ts else ())

    def keep(self, m) -> bool:
        tracks = self._tracks(m)
        if m.status == "ok":
            for t in tracks:
                if t not in self.ok_tracks:
                    self.ok_tracks.add(t)
                    self.later_ok += self.ghost_tracks.pop(t, 0)
            return True
        if any(t in self.ok_tracks for t in tracks):
            return True
        self.by_status[m.status] += 1
        for t in tracks[:1]:  # one count per ghost (a vote's first track stands for it)
            self.ghost_tracks[t] += 1
        return self.show_all

    @property
    def ghosts(self) -> int:
        return sum(self.by_status.values())

    def summary(self) -> dict:
        return {"ghosts": self.ghosts, "by_status": dict(sorted(self.by_status.items())),
                "on_tracks_later_ok": self.later_ok, "printed": self.show_all}

    def text(self) -> str:
        """``12 ghosts not printed (9 invalid, 3 incomplete; --all prints them)`` or '' when none."""
        if not self.ghosts:
            return ""
        parts = ", ".join(f"{v} {k}" for k, v in sorted(self.by_status.items()))
        verb = "printed" if self.show_all else "not printed"
        tail = "" if self.show_all else "; --all prints them"
        later = f", {self.later_ok} on tracks that carried an ok message later" if self.later_ok else ""
        return f"{self.ghosts} ghost{'s' if self.ghosts != 1 else ''} {verb} ({parts}{later}{tail})"
