"""Event frames with the receiver's state drawn on them (headless: OpenCV into arrays, PNG/MP4 files).

A frame covers ``frame_us`` of event time: ON events white, OFF events blue, on black, at the
camera's geometry. Drawn on it: each current track (host/receiver/track.py) as a circle at its
position, green once locked (it has produced good pulses), grey while tentative, labelled
``T<track>`` and ``LED <id>`` once a mode-3 ID was decoded; the last ``keep`` ok messages as text
lines at the bottom (``T<track>: <content>``), and the frame's time at the top.

``FrameRenderer.feed(events)`` returns the frames completed by those events (a frame is complete
once an event at or after its end arrived) as ``(t_start_us, image)``; ``flush()`` the last one.
The renderer feeds the receiver itself; ``take_messages()`` hands out the receiver's messages since
the last call, in order (``npulse receive --view`` publishes them).
"""

from __future__ import annotations

from collections import deque

import numpy as np

ON = (255, 255, 255)
OFF = (255, 128, 0)  # BGR: blue
LOCKED = (0, 220, 0)
TENTATIVE = (150, 150, 150)
TEXT = (0, 220, 255)


class FrameRenderer:
    def __init__(self, receiver, width: int, height: int, frame_us: int = 33_333, keep: int = 4, scale: int = 1):
        if frame_us <= 0:
            raise ValueError("frame_us must be > 0")
        self.rx = receiver
        self.w, self.h = int(width), int(height)
        self.frame_us = int(frame_us)
        self.scale = max(1, int(scale))
        self.last_msgs: deque[str] = deque(maxlen=keep)
        self.t0: int | None = None  # start of the frame being filled
        self.img = self._blank()
        self.stats = {"frames": 0, "messages": 0, "events": 0}
        self.messages: list = []  # every receiver message since the last take_messages()

    def _blank(self) -> np.ndarray:
        return np.zeros((self.h, self.w, 3), dtype=np.uint8)

    def _paint(self, ev: np.ndarray) -> None:
        x, y = ev["x"].astype(np.int64), ev["y"].astype(np.int64)
        ok = (x >= 0) & (x < self.w) & (y >= 0) & (y < self.h)
        on = ok & (ev["p"] > 0)
        off = ok & (ev["p"] <= 0)
        self.img[y[off], x[off]] = OFF
        self.img[y[on], x[on]] = ON

    def _finish(self) -> tuple[int, np.ndarray]:
        import cv2

        img = self.img
        if self.scale > 1:
            img = cv2.resize(img, (self.w * self.scale, self.h * self.scale), interpolation=cv2.INTER_NEAREST)
        s = self.scale
        t_end = self.t0 + self.frame_us
        for tr in self.rx.tracker.tracks:
            locked = tr.last_good_us is not None
            c = (int(round(tr.x * s)), int(round(tr.y * s)))
            col = LOCKED if locked else TENTATIVE
            cv2.circle(img, c, int(max(6, 3 * tr.radius) * s), col, 1)
            label = f"T{tr.id}" + (f" LED {tr.led_id}" if tr.led_id is not None else "")
            cv2.putText(img, label, (c[0] + 8 * s, c[1] - 8 * s), cv2.FONT_HERSHEY_SIMPLEX, 0.4 * s, col, 1)
        cv2.putText(img, f"t = {t_end / 1e6:.3f} s", (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, TEXT, 1)
        H = img.shape[0]
        for i, line in enumerate(reversed(self.last_msgs)):
            cv2.putText(img, line[:80], (6, H - 8 - 16 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.45, TEXT, 1)
        self.stats["frames"] += 1
        return self.t0, img

    def take_messages(self) -> list:
        out, self.messages = self.messages, []
        return out

    def _note(self, msgs) -> None:
        self.messages.extend(msgs)
        for m in msgs:
            if m.status == "ok":
                who = f"T{m.track}" if m.kind == "led" else "vote " + ",".join(map(str, m.tracks))
                self.last_msgs.append(f"{who}: {m.content.describe()}")
                self.stats["messages"] += 1

    def feed(self, events: np.ndarray) -> list[tuple[int, np.ndarray]]:
        out: list[tuple[int, np.ndarray]] = []
        if not len(events):
            return out
        self.stats["events"] += len(events)
        if self.t0 is None:
            self.t0 = (int(events["t"][0]) // self.frame_us) * self.frame_us
        t = events["t"]
        s = 0
        while s < len(events):
            end = self.t0 + self.frame_us
            k = int(np.searchsorted(t, end, side="left"))
            part = events[s:k] if k > s else events[s:s]
            if len(part):
                self._note(self.rx.feed(part))
                self._paint(part)
            if k >= len(events):
                break
            out.append(self._finish())  # an event at or after the frame's end: the frame is complete
            self.img = self._blank()
            self.t0 = end
            s = k
        return out

    def flush(self) -> list[tuple[int, np.ndarray]]:
        self._note(self.rx.flush())
        if self.t0 is None:
            return []
        return [self._finish()]
