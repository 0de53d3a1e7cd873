"""``npulse pose FILE --layout FILE [--camera FILE] [--json] [--plot out.png]``: the rig's pose over
time from a mode-3 recording.

The event file is decoded with the receiver (mode 3: every LED sends its ID); the LED-ID-certified
positions give 2D-3D correspondences with the layout, and PnP gives one pose per 10 ms where LEDs
were seen. Text: one line per time (good poses with position, altitude, yaw; gaps with their
reason), then a summary. ``--json``: one JSON object per time, then ``{"summary": true, ...}``.
The camera: ``--camera`` (a camera JSON/YAML or the simulator's truth JSON), else the truth JSON
next to the event file (``npulse simulate`` writes ``NAME.json`` beside ``NAME.raw``).
"""

from __future__ import annotations

import json
import sys

from npulse.data import resolve

from .errors import PoseError


def register(sub) -> None:
    p = sub.add_parser("pose", help="3D pose over time from a mode-3 recording (LED IDs + PnP)")
    p.add_argument("file", help="event file (mode 3)")
    p.add_argument("--layout", required=True, metavar="FILE|NAME",
                   help="LED layout YAML, or a shipped one by name: uav-kite, lab-panel (codebooks/layouts/)")
    p.add_argument("--camera", metavar="FILE", help="camera intrinsics JSON/YAML or a simulator truth JSON")
    p.add_argument("--codebook", metavar="FILE", help="codebook (default: the built-in paper-90)")
    p.add_argument("--detector", choices=("grid", "dbscan", "pointnet"), default="grid")
    p.add_argument("--format", dest="fmt", default=None, help="event file format (default: detect)")
    p.add_argument("--window-ms", type=float, default=20.0, help="LED positions averaged over this window")
    p.add_argument("--max-reproj-px", type=float, default=2.0, help="a worse fit is reported as a gap (bad-fit)")
    p.add_argument("--json", action="store_true", help="JSON lines, one per time, then a summary")
    p.add_argument("--plot", metavar="PNG", help="write a top-view plot (the paper's Fig. 8)")
    p.add_argument("--mavlink-out", metavar="URL",
                   help="send each good pose as LANDING_TARGET (host/ground/publish.py: MAV_FRAME_BODY_FRD)")
    p.add_argument("--vision-position", action="store_true",
                   help="with --mavlink-out: also VISION_POSITION_ESTIMATE (the rig in the camera frame)")
    p.add_argument("--identity", choices=("companion", "vehicle"), default="companion")
    p.add_argument("--sysid", type=int, default=None)
    p.set_defaults(func=run)


def run(args) -> int:
    from npulse.host.output import emit_json, warn

    from .camera import load_camera, truth_next_to
    from .estimate import check_inputs, estimate, observations_from_file, summary
    from .layout import load_layout

    from npulse.host.extras import require
    from npulse.host.output import check_output_file

    require("cv2", "npulse pose")  # before decoding the whole file
    if args.plot:
        require("matplotlib", "npulse pose --plot")
        check_output_file(args.plot, "--plot")
    layout = load_layout(resolve("layout", args.layout))
    if args.codebook:
        from npulse.protocol.codebook import load_codebook

        cb = load_codebook(resolve("codebook", args.codebook))
    else:
        from npulse.protocol.generated import Paper90Codec

        cb = Paper90Codec.codebook()
    check_inputs(layout, cb)
    truth = None
    cam_path = args.camera or truth_next_to(args.file)
    if cam_path is None:
        raise PoseError(f"{args.file}: no camera intrinsics: pass --camera FILE (a camera JSON/YAML, or the "
                        "simulator's truth JSON)")
    cam = load_camera(cam_path)
    if args.window_ms <= 0:
        raise PoseError("--window-ms must be positive")
    try:
        with open(cam_path, encoding="utf-8") as f:
            d = json.load(f)
        truth = d if isinstance(d, dict) and "samples" in d else None
    except (OSError, ValueError):
        truth = None
    obs, rx, meta = observations_from_file(args.file, cb, args.detector, args.fmt)
    for w in rx.warnings:
        warn(w, "pose")
    if not obs.by_id:
        raise PoseError(f"{args.file}: no LED ID was decoded (is it a mode-3 recording? "
                        f"{rx.stats['messages']} messages, {len(obs.skipped)} kinds skipped: {obs.skipped})")
    poses = estimate(obs, layout, cam, window_us=int(args.window_ms * 1000), max_reproj_px=args.max_reproj_px)
    summ = summary(poses)
    summ.update(file=args.file, layout=layout.path, camera=str(cam_path), codebook=cb.name,
                led_id_messages=obs.messages, leds_seen=obs.ids(), detector=args.detector)
    if args.json:
        for p in poses:
            emit_json(p.to_dict())
        emit_json({"summary": True, **summ})
    else:
        for p in poses:
            d = p.to_dict()
            head = f"{p.t_us / 1000:>10.1f} ms  {p.status:<14} LEDs {','.join(map(str, p.ids)):<8}"
            if p.good:
                x, y, z = d["position_m"]
                print(f"{head} pos ({x:+.3f}, {y:+.3f}, {z:.3f}) m  alt {d['altitude_m']:.3f} m  "
                      f"yaw {d['yaw_deg']:+8.2f} deg  reproj {d['reproj_px']:.2f} px")
            else:
                print(f"{head} gap: {p.reason}")
        s = summ
        line = f"{s['good']} good poses of {s['times']} times ({', '.join(f'{k} {v}' for k, v in s['status'].items())})"
        if s["good"]:
            line += (f"; yaw {s['yaw_start_deg']:+.1f} -> {s['yaw_end_deg']:+.1f} deg (delta {s['delta_yaw_deg']:+.1f}), "
                     f"altitude {s['altitude_mean_m']:.2f} m (min {s['altitude_min_m']:.2f}, max {s['altitude_max_m']:.2f})")
        print(line)
    if args.mavlink_out:
        _publish_poses(args, poses)
    if args.plot:
        from .plot import plot_pose_track

        try:
            plot_pose_track(poses, layout, args.plot, title=str(args.file), truth=truth)
        except OSError as exc:
            raise PoseError(f"{args.plot}: cannot write the plot: {exc.strerror or exc}") from None
    return 0


def _publish_poses(args, poses) -> None:
    """Good poses -> LANDING_TARGET (and VISION_POSITION_ESTIMATE: the rig's position in the
    camera frame, OpenCV axes, and its roll/pitch/yaw in rad; mapping the camera frame to the
    vehicle's local frame is the user's: npulse does not know the camera's mounting)."""
    import math

    from npulse.host.ground.publish import GroundPublisher

    pub = GroundPublisher(args.mavlink_out, args.identity, args.sysid)
    try:
        for p in poses:
            if not p.good:
                continue
            pub.stream_time(int(p.t_us))
            pub.landing_target(int(p.t_us), p.t)
            if args.vision_position:
                r, pi, y = p.angles()
                pub.vision_position(int(p.t_us), p.t, (math.radians(r), math.radians(pi), math.radians(y)))
    finally:
        pub.close()
