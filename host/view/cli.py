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


def run(args) -> int:
    import cv2

    if args.every < 1 or args.frame_us <= 0:
        raise ViewError("--every must be >= 1 and --frame-us > 0")
    mp4 = args.out.lower().endswith(".mp4")
    if not mp4:
        os.makedirs(args.out, exist_ok=True)
    written: list[str] = []
    video = None
    n = 0
    stop = False
    with open_source(args.file, topic=args.topic, fmt=args.fmt) as stream:
        rx = receiver_for(args, stream.meta)
        geo = stream.meta.get("geometry") or [rx.cfg.width, rx.cfg.height]
        r = FrameRenderer(rx, geo[0], geo[1], args.frame_us, scale=args.scale)

        def write(frames) -> bool:
            nonlocal video, n
            for _t, img in frames:
                if args.max_frames is not None and len(written) >= args.max_frames:
                    return True
                if n % args.every == 0:
                    if mp4:
                        if video is None:
                            video = cv2.VideoWriter(args.out, cv2.VideoWriter_fourcc(*"mp4v"),
                                                    1e6 / args.frame_us, (img.shape[1], img.shape[0]))
                            if not video.isOpened():
                                raise ViewError(f"{args.out}: cannot write MP4")
                        video.write(img)
                        written.append(args.out)
                    else:
                        path = os.path.join(args.out, f"frame_{len(written):06d}.png")
                        if not cv2.imwrite(path, img):
                            raise ViewError(f"{path}: cannot write PNG")
                        written.append(path)
                n += 1
            return False

        for chunk in stream:
            if write(r.feed(chunk)):
                stop = True
                break
        if not stop:
            write(r.flush())
    if video is not None:
        video.release()
    summary = {"summary": True, "file": args.file, "out": args.out, "rendered": r.stats["frames"],
               "messages": r.stats["messages"], "events": r.stats["events"], "frames": len(written)}
    if args.json:
        emit_json(summary)
    else:
        print(f"{len(written)} frames -> {args.out} ({r.stats['messages']} messages drawn)")
    return 0
