"""LED ID -> image positions over time, from a mode-3 receiver run.

A track's position is trusted only while it is *certified* to be on its LED: during the copies
of an ``ok`` mode-3 message (``content.kind == 'led_id'``) that carry its ID, the track's pulses
decoded to that LED's ID, so its history samples (every 10 ms while observed) from each such
copy's start to ``COPY_US`` after it are that LED's image positions (a copy of an ID lasts at
most 18 ms; the message's ``end_us`` can reach into stray pulses after the last copy). Outside
those intervals a track may be dark, coasting or dragged by clutter (propellers), and its history
is not used. Messages longer than ``max_message_us`` are not
trusted either (a mode-3 ID message lasts ~0.1 s; a long one spans a decoder resynchronisation).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

MAX_MESSAGE_US = 1_000_000
COPY_US = 20_000


@dataclass
class Observations:
    """Per LED ID an (n, 3) array of (t_us, x, y), sorted by time; plus what was left out."""

    by_id: dict[int, np.ndarray] = field(default_factory=dict)
    messages: int = 0  # ok LED-ID messages used
    skipped: dict[str, int] = field(default_factory=dict)

    def ids(self) -> list[int]:
        return sorted(self.by_id)

    def span_us(self) -> tuple[int, int] | None:
        ts = [a[:, 0] for a in self.by_id.values() if a.size]
        if not ts:
            return None
        t = np.concatenate(ts)
        return int(t.min()), int(t.max())


class ObservationCollector:
    """Feed it the receiver's messages and (after each feed) its live tracks; ``result()`` at the end.

    Tracks are kept by id as they are seen, so histories of tracks that the tracker has since
    dropped are still there."""

    def __init__(self, max_message_us: int = MAX_MESSAGE_US):
        self.tracks: dict[int, object] = {}
        self.msgs: list = []
        self.max_message_us = max_message_us

    def see_tracks(self, tracks) -> None:
        for tr in tracks:
            self.tracks[tr.id] = tr

    def add_messages(self, msgs) -> None:
        for m in msgs:
            if m.kind == "led" and m.content.kind == "led_id":
                self.msgs.append(m)

    def result(self) -> Observations:
        obs = Observations()
        rows: dict[int, list] = {}
        skipped = {"not_ok": 0, "too_long": 0, "no_track": 0, "no_samples": 0}
        for m in self.msgs:
            if m.status != "ok" or m.content.led_id is None:
                skipped["not_ok"] += 1
                continue
            if m.end_us - m.start_us > self.max_message_us:
                skipped["too_long"] += 1
                continue
            tr = self.tracks.get(m.track)
            if tr is None:
                skipped["no_track"] += 1
                continue
            h = np.asarray(tr.history, dtype=np.float64).reshape(-1, 3)
            copies = zip(getattr(m, "copy_starts", ()), getattr(m, "copy_symbols", ()))
            starts = [st for st, syms in copies if tuple(syms) == tuple(m.symbols)]
            if not starts:  # a message without its copies (built by hand): its whole span
                starts, spans = [m.start_us], [m.end_us - m.start_us]
            else:
                spans = [COPY_US] * len(starts)
            inside = np.zeros(len(h), dtype=bool)
            for st, span in zip(starts, spans):
                inside |= (h[:, 0] >= st) & (h[:, 0] <= st + span)
            sel = h[inside]
            if sel.size == 0:
                skipped["no_samples"] += 1
                continue
            rows.setdefault(int(m.content.led_id), []).append(sel)
            obs.messages += 1
        for led, parts in rows.items():
            a = np.concatenate(parts)
            a = a[np.argsort(a[:, 0], kind="stable")]
            # the same sample from two overlapping messages of one track: keep one
            keep = np.ones(len(a), dtype=bool)
            keep[1:] = (np.diff(a[:, 0]) != 0) | (np.abs(np.diff(a[:, 1])) + np.abs(np.diff(a[:, 2])) > 0)
            obs.by_id[led] = a[keep]
        obs.skipped = {k: v for k, v in skipped.items() if v}
        return obs


def positions_at(obs: Observations, t_us: float, half_window_us: float, conflict_px: float = 6.0):
    """(ids, (n, 2) positions, conflicts): each LED's mean position over its samples within
    ``half_window_us`` of ``t_us``. An ID whose samples there disagree by more than
    ``conflict_px`` (two tracks claim it) is left out and listed in ``conflicts``."""
    ids, pts, conflicts = [], [], []
    for led in obs.ids():
        a = obs.by_id[led]
        i0 = np.searchsorted(a[:, 0], t_us - half_window_us, side="left")
        i1 = np.searchsorted(a[:, 0], t_us + half_window_us, side="right")
        if i1 <= i0:
            continue
        s = a[i0:i1, 1:]
        c = s.mean(axis=0)
        if np.max(np.hypot(s[:, 0] - c[0], s[:, 1] - c[1])) > conflict_px:
            conflicts.append(led)
            continue
        ids.append(led)
        pts.append(c)
    return ids, np.array(pts).reshape(-1, 2), conflicts
