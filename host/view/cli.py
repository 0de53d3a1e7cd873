"""``npulse view SOURCE --codebook FILE --out DIR|FILE.mp4``: event frames with the tracked LEDs, their
IDs and the last decoded messages (render.py), headless.

``--out DIR``: PNG frames ``DIR/frame_000000.png``, ... (the folder is created); ``--out X.mp4``: an
MP4 (OpenCV's mp4v) at ``1e6 / --frame-us`` frames per second. ``--max-frames N`` stops after N
frames; ``--every K`` writes every K-th frame (all are rendered: the receiver sees every event).
"""

from __future__ import annotations

import os

from npulse.host.cmd_decode import add_receiver_args, receiver_for
from npulse.host.output import emit_json
from npulse.host.sources import open_source
from npulse.protocol.errors import NpulseError

from .render import FrameRenderer


class ViewError(NpulseError):
    pass


def register(sub) -> None:
    p = sub.add_parser("view", help="render event frames with tracked LEDs and decoded messages (PNG / MP4)",
                       description=__doc__.split("\n\n", 1)[1])
    p.add_argument("file", metavar="SOURCE")
    add_receiver_args(p)
    p.add_argument("--topic")
    p.add_argument("--out", required=True, metavar="DIR|FILE.mp4")
    p.add_argument("--frame-us", type=int, default=33_333)
    p.add_argument("--max-frames", type=int, default=None)
    p.add_argument("--every", type=int, default=1)
    p.add_argument("--scale", type=int, default=1)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


class FrameSink:
    """Where rendered frames go: PNG files ``DIR/frame_000000.png``, ... or one MP4 (OpenCV's mp4v at
    ``1e6 / frame_us`` fps), every ``every``-th frame, at most ``max_frames`` written; ``out=None``:
    an OpenCV window (only where a display is available: else ``ViewError`` asking for ``--out``)."""

    def __init__(self, out: str | None, frame_us: int, every: int = 1, max_frames: int | None = None):
        import cv2

        if every < 1 or frame_us <= 0:
            raise ViewError("--every must be >= 1 and --frame-us > 0")
        self.cv2, self.out, self.frame_us = cv2, out, frame_us
        self.every, self.max_frames = every, max_frames
        self.mp4 = out is not None and out.lower().endswith(".mp4")
        if out is None and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise ViewError("no display here: give --out DIR (PNG frames) or --out FILE.mp4")
        if out is not None and not self.mp4:
            os.makedirs(out, exist_ok=True)
        self.written: list[str] = []
        self.video = None
        self.n = 0

    @property
    def full(self) -> bool:
        return self.max_frames is not None and len(self.written) >= self.max_frames

    def write(self, frames) -> bool:
        """Write what is due of ``frames``; True once ``max_frames`` were written."""
        cv2 = self.cv2
        for _t, img in frames:
            if self.full:
                return True
            if self.n % self.every == 0:
                if self.out is None:
                    try:
                        cv2.imshow("npulse", img)
                        cv2.waitKey(1)
                    except cv2.error as exc:
                        raise ViewError(f"cannot open a window ({exc}): give --out DIR or --out FILE.mp4") from None
                    self.written.append("window")
                elif self.mp4:
                    if self.video is None:
                        self.video = cv2.VideoWriter(self.out, cv2.VideoWriter_fourcc(*"mp4v"),
                                                     1e6 / self.frame_us, (img.shape[1], img.shape[0]))
                        if not self.video.isOpened():
                            raise ViewError(f"{self.out}: cannot write MP4")
                    self.video.write(img)
                    self.written.append(self.out)
                else:
                    path = os.path.join(self.out, f"frame_{len(self.written):06d}.png")
                    if not cv2.imwrite(path, img):
                        raise ViewError(f"{path}: cannot write PNG")
                    self.written.append(path)
            self.n += 1
        return self.full

    def close(self) -> None:
        if self.video is not None:
            self.video.release()
            self.video = None
        if self.out is None and self.written:
            self.cv2.destroyAllWindows()


def run(args) -> int:
    sink = FrameSink(args.out, args.frame_us, args.every, args.max_frames)
    stop = False
    try:
        with open_source(args.file, topic=args.topic, fmt=args.fmt) as stream:
            rx = receiver_for(args, stream.meta)
            geo = stream.meta.get("geometry") or [rx.cfg.width, rx.cfg.height]
            r = FrameRenderer(rx, geo[0], geo[1], args.frame_us, scale=args.scale)
            for chunk in stream:
                frames = r.feed(chunk)
                r.take_messages()
                if sink.write(frames):
                    stop = True
                    break
            if not stop:
                sink.write(r.flush())
    finally:
        sink.close()
    written = sink.written
    summary = {"summary": True, "file": args.file, "out": args.out, "rendered": r.stats["frames"],
               "messages": r.stats["messages"], "events": r.stats["events"], "frames": len(written)}
    if args.json:
        emit_json(summary)
    else:
        print(f"{len(written)} frames -> {args.out} ({r.stats['messages']} messages drawn)")
    return 0
