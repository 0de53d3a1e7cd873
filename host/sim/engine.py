"""The simulator: ``simulate``, ``iter_simulate``, ``write_simulation``.

Time is cut into slices (10 ms by default). In each slice:

- the LED stage runs the pixel model (``pixel.py``) on the pixels that matter: the footprints of the
  LEDs that are ON at some point of the slice (point-spread function out to where it can still
  make a pixel fire) plus the pixels still relaxing from earlier slices. The input of every pixel
  is piecewise constant: pieces end at the LED edges (exact µs from the timeline) and on a motion
  grid (``motion_step_us``) on which the rig's pose is sampled;
- background activity (leak, shot noise, hot pixels) is drawn as Poisson processes;
- lamp flicker events come from the per-pixel template sampler (``lighting.py``);
- propeller blade events from the analytic sampler (``props.py``).

Events are merged and sorted by timestamp; those before the end of the slice are emitted, later
ones (latency, jitter) wait for the next slice, so the stream is globally time ordered. Every
random draw is keyed by (scenario name, seed) and the slice index: a run is a pure function of
(scenario, seed, duration, slice length), and a longer run extends a shorter one exactly.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.protocol.timeline import build_timeline, read_edges_csv

from . import lighting as lt
from .airframe import blade_gap_px, pixel_coverage, signed_distance_px
from .errors import SimError
from .optics import Camera, lambertian, point_source_scale
from .pixel import disc_select, time_argsort
from .props import prop_events
from .scenarios import Scenario, get_scenario, schedule
from .scene import HoverMotion, Propellers, R_LEVEL, Rig, StaticRig, kite_leds, panel_leds
from .presets import RANDOM, RANDOM_RANGES, apply_preset, preset_overrides
from .sensor import Sensor, SensorParams, seed_material

DEFAULT_SLICE_US = 10_000
TRUTH_DT_US = 10_000
TRUTH_SCHEMA = 1
SOURCES = ("led", "noise", "flicker", "props", "frame")  # "frame": airframe edges (issue 12), only with one


@dataclass
class SimResult:
    """Events (EVENT_DTYPE, sorted by t) and the ground truth (a JSON-ready dict)."""

    events: np.ndarray
    truth: dict


def _check_seed(seed) -> int:
    try:
        s = int(seed)
    except (TypeError, ValueError):
        raise SimError(f"seed must be an integer, got {seed!r}") from None
    if s < 0 or s >= 1 << 63 or s != seed:
        raise SimError(f"seed must be an integer in 0..2^63-1, got {seed!r}")
    return s


def _check_duration(duration_s, default: float) -> int:
    d = default if duration_s is None else duration_s
    try:
        d = float(d)
    except (TypeError, ValueError):
        raise SimError(f"duration must be a number of seconds, got {duration_s!r}") from None
    if not math.isfinite(d) or d <= 0:
        raise SimError(f"duration must be a positive number of seconds, got {duration_s!r}")
    if d > 24 * 3600:
        raise SimError(f"duration {d:g} s is longer than a day")
    return int(round(d * 1e6))


def _load_edges(edges, leds: int) -> list[np.ndarray]:
    if isinstance(edges, (str, os.PathLike)):
        try:
            edges = read_edges_csv(edges)
        except OSError as e:
            raise SimError(f"{os.fspath(edges)}: cannot read the edge CSV: {e.strerror or e}") from None
        except UnicodeDecodeError:
            raise SimError(f"{os.fspath(edges)}: not a text CSV of edges (led,t_us,level)") from None
    out = [np.asarray(e, dtype=np.int64) for e in edges]
    if len(out) > leds:
        raise SimError(f"the edge list has {len(out)} LEDs, the rig has {leds}")
    for i, e in enumerate(out):
        if e.ndim != 1 or np.any(np.diff(e) <= 0):
            raise SimError(f"LED {i} edge times are not strictly increasing")
        if e.size and e[0] < 0:
            raise SimError(f"LED {i} has an edge before time 0 ({int(e[0])} µs)")
    while len(out) < leds:
        out.append(np.zeros(0, dtype=np.int64))
    return out


def _signed_timeline(cb, trs, scheme: str, key: bytes | None, drone: int | None = None):
    """The timeline; a codebook with link.auth signs every message (key None: the all-zero key,
    counters from 0; SPEC.md 1, Authentication). The truth keeps the data symbols: the transmissions
    and copies of the returned timeline are the unsigned ones, its edges the signed ones."""
    if cb.link.auth is None:
        return build_timeline(cb, trs, scheme, drone=drone)
    from dataclasses import replace as _replace

    from npulse.protocol.auth import sign_transmissions

    signed, _ = sign_transmissions(cb, trs, key if key is not None else bytes(32), 0)
    tl = build_timeline(cb, signed, scheme, drone=drone)
    a = cb.link.auth.symbols
    tl.transmissions = list(trs)
    tl.copies = [_replace(c, symbols=c.symbols[:len(c.symbols) - a]) for c in tl.copies]
    return tl


class World:
    """Everything one simulation run needs; ``iter_events`` runs it."""

    def __init__(self, scenario, seed: int = 0, duration_s=None, edges=None,
                 slice_us: int = DEFAULT_SLICE_US, codebook=None, sensor_preset: str | None = None,
                 auth_key: bytes | None = None):
        scn: Scenario = get_scenario(scenario)
        self.scn = scn
        self.seed = _check_seed(seed)
        self.duration_us = _check_duration(duration_s, scn.duration_s)
        if int(slice_us) != slice_us or not 1000 <= slice_us <= 200_000:
            raise SimError(f"slice_us must be an integer in 1000..200000, got {slice_us!r}")
        self.slice_us = int(slice_us)
        self.base_seed = seed_material(scn.name, self.seed)
        ss = np.random.SeedSequence(self.base_seed)
        s_sensor, s_scene, s_sched, s_light = ss.spawn(4)
        hash_seed = int(ss.generate_state(2, np.uint64)[0])

        cam = Camera(scn.lens_mm, scn.f_number, scn.k1, scn.k2)
        self.cam = cam
        self.psf = scn.psf
        # the scenario's biases, then the named preset on top (presets.py); without one the
        # scenario's own default preset (None for all but the issue-12 scenarios)
        preset = sensor_preset if sensor_preset is not None else scn.sensor_preset
        self.sensor_drawn = None
        if preset == RANDOM:  # drawn from its own stream: scene and messages as without it
            rng_p = np.random.default_rng(np.random.SeedSequence(self.base_seed + [0x5E45]))
            self.sensor_drawn = preset_overrides(RANDOM, rng_p)
            sp = SensorParams().with_(**dict(scn.sensor)).with_(**self.sensor_drawn)
        else:
            sp = apply_preset(SensorParams().with_(**dict(scn.sensor)), preset)
        self.sensor_preset = preset
        self.sp = sp
        self.sensor = Sensor(sp, cam.width, cam.height, np.random.default_rng(s_sensor), hash_seed)

        rng = np.random.default_rng(s_scene)
        self.altitude_m = None
        self.frame = None
        from npulse.protocol.generated import Paper90Codec

        self.cb = codebook if codebook is not None else Paper90Codec.codebook()
        self.fleet = None
        if scn.drones > 1:  # several bodies (host/sim/fleet.py): LEDs 4k..4k+3 are drone k's
            from .fleet import draw_fleet

            self.fleet, self.altitude_m = draw_fleet(scn, cam, rng, self.cb)
            motion, leds, props = self.fleet.motion, self.fleet.leds_body, None
        elif scn.rig == "panel":
            off = rng.uniform(-0.03, 0.03, 2)
            motion = StaticRig(np.array([off[0], off[1], scn.distance_m]), R_LEVEL.copy())
            leds = panel_leds()
            props = None
        elif scn.rig == "uav":
            self.altitude_m = float(rng.uniform(*scn.altitude_m))
            motion = HoverMotion.draw(rng, self.altitude_m, scn.drift_m, 0.4, scn.yaw_rate_dps, 2.0,
                                      scn.vib_mm, scn.vib_deg, (20.0, 60.0))
            if scn.frame is None:
                leds = kite_leds() + np.array([0.0, 0.0, 0.15])
                props = Propellers.hexarotor(rng, blade_contrast=scn.blade_contrast) if scn.props else None
            else:  # issue 12: LEDs on a dark airframe (airframe.py)
                self.frame = scn.frame
                leds = scn.frame.led_positions()
                props = (Propellers.hexarotor(rng, arm_m=scn.frame.arm_m, z_m=scn.frame.rotor_z_m,
                                              radius_m=scn.frame.rotor_r_m, blade_contrast=scn.blade_contrast)
                         if scn.props else None)
        else:  # pragma: no cover - scenarios are validated at definition
            raise SimError(f"unknown rig {scn.rig!r}")
        self.rig = self.fleet or Rig(leds, np.array([0.0, 0.0, 1.0]), motion, scn.led_cd, props)
        self.static = isinstance(motion, StaticRig)
        self.P = leds.shape[0]

        li = scn.lighting
        rng_l = np.random.default_rng(s_light)
        vig = lt.vignetting(cam)
        if li.texture_sigma > 0:
            self.bg = lt.texture(cam, rng_l, li.mean_cd, li.texture_sigma) * vig
        else:
            self.bg = np.full(cam.width * cam.height, li.mean_cd) * vig
        self.flicker = None
        if li.flicker_hz > 0 and li.flicker_depth > 0:
            share = lt.smooth_field(cam, rng_l, *li.flicker_share)
            self.flicker = lt.flicker_template(self.bg, share, li.flicker_depth, li.flicker_hz,
                                               self.sensor.th_on, self.sensor.th_off, sp.k_pr_s,
                                               sp.tau_fo_us, sp.jitter_us, sp.jitter_ref_cd,
                                               sp.jitter_max_us, rng_l)
        self.rayx = self.rayy = None
        if props is not None or self.frame is not None:
            v, u = np.mgrid[0:cam.height, 0:cam.width]
            self.rayx, self.rayy = cam.undistort(u.ravel(), v.ravel())

        self.timeline = None
        self.timelines = None  # drones > 1: one per drone
        self.edges_source = "protocol"
        if edges is None and self.fleet is not None:
            from .fleet import fleet_timelines

            self.timelines = fleet_timelines(scn, self.cb, self.fleet, s_sched, self.duration_us, self.altitude_m,
                                             schedule)
            self.edges = [np.asarray(e, dtype=np.int64) for tl in self.timelines for e in tl.edges]
        elif edges is None:
            trs = schedule(scn, self.cb, np.random.default_rng(s_sched), self.duration_us,
                           self.altitude_m or 0.0)
            # a codebook with transmitter IDs: the single drone is drone 1
            self.timeline = _signed_timeline(self.cb, trs, scn.scheme, auth_key,
                                             drone=1 if self.cb.link.drone_ids else None)
            self.edges = [np.asarray(e, dtype=np.int64) for e in self.timeline.edges]
        else:
            self.edges_source = f"edges-csv:{os.fspath(edges)}" if isinstance(edges, (str, os.PathLike)) else "edges"
            self.edges = _load_edges(edges, self.P)
        self.t_on_us = float(self.cb.link.t_on)
        self.level_bw = 0.05 * sp.k_pr_s * min(sp.theta_on, sp.theta_off) / (self.t_on_us * 1e-6)
        self.relax = np.zeros(0, dtype=np.int64)
        # the frame: the luminance each pixel's state last followed (sky until first simulated)
        self.frame_I = self.bg.copy() if self.frame is not None else None
        self._static_cache = None
        self.counts = dict.fromkeys(SOURCES if self.frame is not None else SOURCES[:4], 0)

    # -- the LED stage -----------------------------------------------------------------------

    def _led_geometry(self, tm_us: np.ndarray):
        pts, cos_emit = self.rig.led_camera(tm_us * 1e-6)
        uv, cosf = self.cam.project(pts)
        dist = np.linalg.norm(pts, axis=2)
        scale = point_source_scale(self.rig.led_cd * lambertian(cos_emit), dist, cosf, self.cam)
        scale = np.where(pts[..., 2] > 0, scale, 0.0)
        if self.frame is not None:  # hooded LEDs: the visible part of the emitter
            R, C = self.rig.motion.pose(tm_us * 1e-6)
            scale = scale * self.frame.visible_fraction(R, C, pts)
        return uv, scale

    # -- the airframe (issue 12) -----------------------------------------------------------------

    FRAME_BAND_PX = 3.0  # pixels this close to the outline (at the slice's middle) may change
    FRAME_TOL = 0.01  # log-luminance change that puts a pixel into the simulated set

    def _frame_candidates(self, t0: int, t1: int) -> np.ndarray:
        """Pixels whose frame coverage may change in [t0, t1) or differs from what they follow."""
        fr, cam = self.frame, self.cam
        W, H = cam.width, cam.height
        R, C = self.rig.motion.pose(np.array([(t0 + t1) * 0.5e-6]))
        R, C = R[0], C[0]
        a = np.linspace(0, 2 * math.pi, 24, endpoint=False)
        rr = fr.arm_m + fr.motor_r_m
        ring = np.column_stack((rr * np.cos(a), rr * np.sin(a), np.full(a.size, fr.frame_z_m)))
        pc = C[None, :] + ring @ R.T
        if np.any(pc[:, 2] <= 0.05):
            return np.zeros(0, np.int64)
        uv, _ = cam.project(pc)
        m = self.FRAME_BAND_PX + 2
        u0 = max(0, int(math.floor(uv[:, 0].min() - m)))
        u1 = min(W - 1, int(math.ceil(uv[:, 0].max() + m)))
        v0 = max(0, int(math.floor(uv[:, 1].min() - m)))
        v1 = min(H - 1, int(math.ceil(uv[:, 1].max() + m)))
        if u1 < u0 or v1 < v0:
            return np.zeros(0, np.int64)
        vv, uu = np.mgrid[v0:v1 + 1, u0:u1 + 1]
        pix = (vv * W + uu).ravel()
        sd = signed_distance_px(fr, self.rayx[pix], self.rayy[pix], R, C, cam.f_px)
        cov = np.clip(0.5 - sd, 0.0, 1.0)
        lvl = self.bg[pix] * (1.0 - cov * (1.0 - fr.contrast))
        changed = np.abs(np.log(lvl + self.sp.dark_cd) - np.log(self.frame_I[pix] + self.sp.dark_cd)) > self.FRAME_TOL
        return pix[(np.abs(sd) < self.FRAME_BAND_PX) | changed]

    def _frame_coverage(self, idx: np.ndarray, tm_us: np.ndarray) -> np.ndarray:
        """(len(idx), M) coverage of pixels ``idx`` by the frame at the motion steps ``tm_us``."""
        R, C = self.rig.motion.pose(tm_us * 1e-6)
        cov = np.empty((idx.size, tm_us.size))
        rx, ry = self.rayx[idx], self.rayy[idx]
        for m in range(tm_us.size):
            cov[:, m] = pixel_coverage(self.frame, rx, ry, R[m], C[m], self.cam.f_px)
        return cov

    def _frame_occluder(self, R: np.ndarray, C: np.ndarray):
        """Coverage of given pixels by the frame at pose (R, C): what hides the blades (props.py)."""
        fr = self.frame
        return lambda pix: (pixel_coverage(fr, self.rayx[pix], self.rayy[pix], R, C, self.cam.f_px), fr.contrast)

    def _footprint(self, uv: np.ndarray, scale: np.ndarray, active: np.ndarray):
        W, H = self.cam.width, self.cam.height
        M = uv.shape[0]
        parts = [self.relax]
        radii = np.zeros(self.P)
        for k in np.flatnonzero(active):
            u = uv[:, k, 0]
            v = uv[:, k, 1]
            if scale[:, k].max() <= 0:
                continue
            ui = int(np.clip(round(float(u.mean())), 0, W - 1))
            vi = int(np.clip(round(float(v.mean())), 0, H - 1))
            level = max(0.08 * self.bg[vi * W + ui], self.level_bw)
            r = self.psf.radius_for(float(scale[:, k].max()), level)
            radii[k] = r
            u0 = max(0, int(math.floor(u.min() - r)))
            u1 = min(W - 1, int(math.ceil(u.max() + r)))
            v0 = max(0, int(math.floor(v.min() - r)))
            v1 = min(H - 1, int(math.ceil(v.max() + r)))
            if u1 < u0 or v1 < v0:
                continue
            parts.append(disc_select(u0, u1, v0, v1, np.ascontiguousarray(u), np.ascontiguousarray(v),
                                     float((r + 0.5) ** 2), W))
        idx = np.unique(np.concatenate(parts))
        amp = np.zeros((idx.size, self.P, M))
        if idx.size:
            pu = (idx % W).astype(np.float64)
            pv = (idx // W).astype(np.float64)
            for k in np.flatnonzero(radii > 0):
                # the PSF only where it is kept (within the radius of the LED at that step; elsewhere
                # amp stays 0), first cut to the box around the LED's track with a pixel of margin
                # (u, v are finite here: the footprint above needs them so)
                u = uv[:, k, 0]
                v = uv[:, k, 1]
                box = radii[k] + 1.5
                rows = np.flatnonzero((pu >= u.min() - box) & (pu <= u.max() + box) & (pv >= v.min() - box)
                                      & (pv <= v.max() + box))
                dx = pu[rows, None] - u[None, :]
                dy = pv[rows, None] - v[None, :]
                near = dx * dx + dy * dy <= (radii[k] + 0.5) ** 2
                f = np.zeros((rows.size, M))
                f[near] = self.psf.fraction(dx[near], dy[near]) * np.broadcast_to(scale[:, k], near.shape)[near]
                amp[rows, k, :] = f
        return idx, amp

    def _led_stage(self, t0: int, t1: int):
        active = np.zeros(self.P, dtype=bool)
        for k, e in enumerate(self.edges):
            if e.size:
                i0 = np.searchsorted(e, t0, side="right")
                active[k] = (i0 % 2 == 1) or (i0 < e.size and e[i0] < t1)
        if self.frame is None and not active.any() and not self.relax.size:
            return None
        if self.static:
            M = 1
            step = float(t1 - t0)
            if self._static_cache is None:
                uv, scale = self._led_geometry(np.array([0.0]))
                self._static_cache = (uv, scale)
            uv, scale = self._static_cache
        else:
            M = max(1, int(math.ceil((t1 - t0) / self.scn.motion_step_us)))
            step = (t1 - t0) / M
            uv, scale = self._led_geometry(t0 + (np.arange(M) + 0.5) * step)
        idx, amp = self._footprint(uv, scale, active)
        frame_cov = None
        if self.frame is not None:
            # the frame as one more always-on source of negative light: I = sky (1 - cov (1 - c)),
            # the state starting from the slice's first step (activation at that level)
            idx_f = np.union1d(idx, self._frame_candidates(t0, t1))
            if idx_f.size != idx.size:
                a2 = np.zeros((idx_f.size, self.P, M))
                a2[np.searchsorted(idx_f, idx)] = amp
                idx, amp = idx_f, a2
            frame_cov = self._frame_coverage(idx, t0 + (np.arange(M) + 0.5) * step)
        if not idx.size:
            self.relax = idx
            return None
        bounds = [np.array([t0, t1], dtype=np.float64), t0 + step * np.arange(1, M)]
        for k in np.flatnonzero(active):
            e = self.edges[k]
            a = np.searchsorted(e, t0, side="right")
            b = np.searchsorted(e, t1, side="left")
            bounds.append(e[a:b].astype(np.float64))
        bt = np.unique(np.concatenate(bounds))
        starts = bt[:-1]
        piece_m = np.clip(((starts - t0) // step).astype(np.int64), 0, M - 1)
        lv = np.zeros((starts.size, self.P))
        for k in np.flatnonzero(active):
            lv[:, k] = np.searchsorted(self.edges[k], starts, side="right") % 2
        bg = self.bg[idx]
        bg_end = bg
        if frame_cov is not None:
            dark = bg * (1.0 - self.frame.contrast)
            amp = np.concatenate((amp, (dark[:, None] * (frame_cov[:, :1] - frame_cov))[:, None, :]), axis=1)
            lv = np.concatenate((lv, np.ones((lv.shape[0], 1))), axis=1)
            bg_end = bg - dark * frame_cov[:, -1]
            bg = bg - dark * frame_cov[:, 0]
            self.frame_I[idx] = bg_end
        pix, t, p = self.sensor.run(idx, bg, amp, bt, piece_m, lv)
        self.relax = self.sensor.still_relaxing(idx, bg_end)
        if frame_cov is not None:  # events of pixels no LED reaches are the frame's
            lit = idx[np.any(amp[:, :self.P, :] > 0, axis=(1, 2))]
            return pix, t, p, np.where(np.isin(pix, lit), 0, 4).astype(np.int8)
        return pix, t, p

    # -- the whole slice ---------------------------------------------------------------------

    def _slice_rng(self, k: int) -> np.random.Generator:
        return np.random.default_rng(self.base_seed + [0x51CE, int(k)])

    def _slice(self, t0: int, t1: int):
        parts = []
        r = self._led_stage(t0, t1)
        if r is not None and len(r) == 4:
            fr = r[3] == 4
            parts.append((0, (r[0][~fr], r[1][~fr], r[2][~fr])))
            parts.append((4, (r[0][fr], r[1][fr], r[2][fr])))
        elif r is not None:
            parts.append((0, r))
        rng = self._slice_rng(t0 // self.slice_us)
        parts.append((1, self.sensor.noise(t0, t1, rng, self.scn.lighting.shot_scale)))
        if self.flicker is not None:
            parts.append((2, lt.flicker_events(self.flicker, t0, t1, self.sp.latency_us, rng)))
        if self.rig.props is not None:
            R, C = self.rig.motion.pose(np.array([(t0 + t1) * 0.5e-6]))
            occl = self._frame_occluder(R[0], C[0]) if self.frame is not None else None
            parts.append((3, prop_events(self.rig.props, R[0], C[0], self.cam, self.rayx, self.rayy,
                                         self.bg, self.sensor, t0, t1, rng, occluder=occl)))
        pix = np.concatenate([q[0] for _, q in parts])
        t = np.floor(np.concatenate([q[1] for _, q in parts])).astype(np.int64)
        p = np.concatenate([q[2] for _, q in parts]).astype(np.int8)
        src = np.concatenate([np.full(q[0].size, s, dtype=np.int8) for s, q in parts])
        return pix, t, p, src

    def iter_events(self, with_source: bool = False):
        """Yield time-ordered EVENT_DTYPE chunks (one per slice that has events); with
        ``with_source``, (chunk, source) pairs where source indexes SOURCES (led, noise,
        flicker, props, frame)."""
        W = self.cam.width
        pend = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int8), np.zeros(0, np.int8))
        T = self.duration_us
        for t0 in range(0, T, self.slice_us):
            t1 = t0 + self.slice_us
            pix, t, p, src = self._slice(t0, t1)
            pix = np.concatenate((pend[0], pix))
            t = np.concatenate((pend[1], t))
            p = np.concatenate((pend[2], p))
            src = np.concatenate((pend[3], src))
            keep = t < T
            if not keep.all():
                pix, t, p, src = pix[keep], t[keep], p[keep], src[keep]
            order = time_argsort(t)
            pix, t, p, src = pix[order], t[order], p[order], src[order]
            n_out = int(np.searchsorted(t, min(t1, T), side="left"))
            pend = (pix[n_out:], t[n_out:], p[n_out:], src[n_out:])
            if n_out:
                ev = np.empty(n_out, dtype=EVENT_DTYPE)
                ev["x"] = pix[:n_out] % W
                ev["y"] = pix[:n_out] // W
                ev["t"] = t[:n_out]
                ev["p"] = p[:n_out]
                c = np.bincount(src[:n_out], minlength=len(SOURCES))
                for i, s in enumerate(SOURCES):
                    if s in self.counts:
                        self.counts[s] += int(c[i])
                yield (ev, src[:n_out].copy()) if with_source else ev

    # -- ground truth ------------------------------------------------------------------------

    def truth(self) -> dict:
        scn = self.scn
        T = self.duration_us
        ts = np.arange(0, T + 1, TRUTH_DT_US, dtype=np.int64)
        pts, cos_emit = self.rig.led_camera(ts * 1e-6)
        uv, _ = self.cam.project(pts)
        inside = ((uv[..., 0] >= -0.5) & (uv[..., 0] <= self.cam.width - 0.5) & (uv[..., 1] >= -0.5)
                  & (uv[..., 1] <= self.cam.height - 0.5) & (pts[..., 2] > 0))
        R, C = self.rig.motion.pose(ts * 1e-6)
        if isinstance(self.rig.motion, HoverMotion):
            rpy = self.rig.motion.angles(ts * 1e-6)
        else:
            rpy = np.zeros((ts.size, 3))
        on = np.stack([np.searchsorted(e, ts, side="right") % 2 for e in self.edges], axis=1)
        transmissions = []
        if self.timelines is not None:
            from .fleet import truth_transmissions

            transmissions = truth_transmissions(self.timelines, self.fleet.drone_ids, self.cb.link.leds, T)
        elif self.timeline is not None:
            tl = self.timeline
            for i, tr in enumerate(tl.transmissions):
                copies = [c for c in tl.copies if c.transmission == i]
                transmissions.append({
                    "index": i, "mode": tr.mode, "label": tr.label,
                    "requested_start_us": tr.start_us, "start_us": int(tl.transmission_starts[i]),
                    "per_led": [list(m) for m in tr.per_led], "drone": self.timeline.drone,
                    "complete": all(c.end_us <= T for c in copies),
                    "copies": [{"led": c.led, "copy": c.copy, "start_us": int(c.start_us),
                                "end_us": int(c.end_us), "slot_us": int(c.slot_us),
                                "symbols": list(c.symbols)} for c in copies],
                })
        props = self.rig.props
        extra_samples, leds_extra = self._hard_truth(ts, R, C, pts, uv, inside)
        return {
            "npulse_sim_truth": TRUTH_SCHEMA,
            "scenario": scn.name,
            "description": scn.description,
            "seed": self.seed,
            "duration_us": T,
            "slice_us": self.slice_us,
            "time_base": "µs from the start of the simulation (event t and edge times alike)",
            "camera": self.cam.to_dict(),
            "psf": self.psf.__dict__.copy(),
            "sensor": self.sp.to_dict(),
            "sensor_preset": self.sensor_preset,
            **({"sensor_drawn": self.sensor_drawn, "sensor_ranges": {k: list(v) for k, v in RANDOM_RANGES.items()}}
               if self.sensor_drawn is not None else {}),
            "lighting": scn.lighting.to_dict(),
            "scenario_params": scn.to_dict(),
            "codebook": {"name": self.cb.name, "fingerprint": self.cb.fingerprint,
                         "link": {"pulse_period_us": self.cb.link.t_p, "pulse_on_us": self.cb.link.t_on}},
            "scheme": scn.scheme,
            "timeline_source": self.edges_source,
            "transmissions": transmissions,
            "led_edges_us": [e.tolist() for e in self.edges],
            "leds": {"count": self.P, "body_m": np.round(self.rig.leds_body, 6).tolist(),
                     "normal_body": self.rig.normal_body.tolist(), "intensity_cd": self.rig.led_cd,
                     "geometry": "lab panel 12 x 11 cm" if scn.rig == "panel"
                     else "kite, diagonals 56 x 30 cm, 15 cm under the body centre" if self.frame is None
                     else "on the airframe (see airframe.mounts)", **leds_extra},
            "airframe": self.frame.describe() if self.frame is not None else None,
            "rig": {"kind": scn.rig, "altitude_m": self.altitude_m, "motion": self.rig.motion.describe(),
                    "frames": "camera: x right, y down, z optical axis; body: x fwd, y right, z down; "
                              "camera point = position + R @ body point; R = diag(1,-1,-1) Rz(yaw) Ry(pitch) Rx(roll)"},
            "propellers": props.describe() if props is not None else None,
            "drones": None if self.fleet is None else {"ids": self.fleet.drone_ids,
                                                       "separation_m": round(self.fleet.separation_m, 4),
                                                       "bodies": self.fleet.describe()},
            "samples": {
                "dt_us": TRUTH_DT_US,
                "t_us": ts.tolist(),
                "led_px": np.round(uv, 3).tolist(),
                "led_in_image": inside.astype(int).tolist(),
                "led_range_m": np.round(np.linalg.norm(pts, axis=2), 4).tolist(),
                "led_on": on.astype(int).tolist(),
                "position_m": np.round(C, 5).tolist(),
                "rpy_rad": np.round(rpy, 6).tolist(),
                "R_body_to_camera": np.round(R, 6).tolist(),
                **extra_samples,
            },
            "flicker": None if self.flicker is None else {
                "freq_hz": self.flicker.freq_hz, "active_pixels": self.flicker.active_pixels,
                "events_per_cycle": self.flicker.events_per_cycle},
            "event_counts": dict(self.counts),
        }


    def _hard_truth(self, ts, R, C, pts, uv, inside):
        """Issue-12 truth: per sample and LED the blade-tip distance in the image (``led_blade_px``,
        airframe.blade_gap_px: to the nearest swept point the frame does not hide; rigs with propellers) and the hooded LEDs' visible fraction
        (``led_visible``, airframe); per LED a summary of the distance while in the image."""
        samples, leds = {}, {}
        if self.rig.props is not None:
            gap = blade_gap_px(self.cam, self.rig.props, R, C, uv, frame=self.frame)
            samples["led_blade_px"] = np.round(gap, 3).tolist()
            summ = []
            for k in range(self.P):
                g = gap[inside[:, k].astype(bool), k]
                summ.append(None if not g.size else {"min": round(float(g.min()), 3),
                                                      "median": round(float(np.median(g)), 3),
                                                      "max": round(float(g.max()), 3)})
            leds["blade_px"] = summ
            leds["blade_px_rule"] = ("image distance from the LED to the nearest point a blade sweeps "
                                     "(projected hub..tip annulus of every rotor; 0: a blade passes over it)")
        if self.frame is not None:
            samples["led_visible"] = np.round(self.frame.visible_fraction(R, C, pts), 4).tolist()
            leds["mounts"] = [m.to_dict() for m in self.frame.mounts]
        return samples, leds


def iter_simulate(scenario, seed: int = 0, duration_s=None, edges=None, slice_us: int = DEFAULT_SLICE_US,
                  codebook=None, sensor_preset: str | None = None):
    """Time-ordered event chunks (EVENT_DTYPE) of a simulation; memory bounded by one slice."""
    yield from World(scenario, seed, duration_s, edges, slice_us, codebook, sensor_preset).iter_events()


def simulate(scenario, seed: int = 0, duration_s=None, edges=None, slice_us: int = DEFAULT_SLICE_US,
             codebook=None, sensor_preset: str | None = None) -> SimResult:
    """Run a whole simulation in memory: all events (sorted by t) and the ground truth.
    ``codebook``: a ``Codebook`` (default paper-90); ``sensor_preset``: a name from presets.py."""
    w = World(scenario, seed, duration_s, edges, slice_us, codebook, sensor_preset)
    chunks = list(w.iter_events())
    ev = np.concatenate(chunks) if chunks else np.zeros(0, dtype=EVENT_DTYPE)
    truth = w.truth()
    truth["event_counts"]["total"] = int(ev.size)
    return SimResult(ev, truth)


def truth_path(out_raw) -> Path:
    p = Path(out_raw)
    return p.with_suffix(".json") if p.suffix else p.with_name(p.name + ".json")


def write_simulation(scenario, seed: int = 0, duration_s=None, out_raw="sim.raw", edges=None,
                     slice_us: int = DEFAULT_SLICE_US, codebook=None, sensor_preset: str | None = None) -> dict:
    """Write the events as EVT 3.0 RAW to ``out_raw`` and the ground truth next to it
    (same stem, ``.json``). Returns the truth dict (with the event file name and counts)."""
    from npulse.host.events.evt3write import Evt3Writer

    w = World(scenario, seed, duration_s, edges, slice_us, codebook, sensor_preset)
    out_raw = Path(out_raw)
    header = [f"npulse_sim_scenario {w.scn.name}", f"npulse_sim_seed {w.seed}"]
    n = 0
    with Evt3Writer(out_raw, geometry=(w.cam.width, w.cam.height), header=header) as wr:
        for ev in w.iter_events():
            wr.write(ev)
            n += ev.size
    truth = w.truth()
    truth["event_counts"]["total"] = n
    truth["events_file"] = {"path": out_raw.name, "format": "evt3", "count": n,
                            "geometry": [w.cam.width, w.cam.height]}
    tp = truth_path(out_raw)
    try:
        with open(tp, "w", encoding="utf-8") as f:
            json.dump(truth, f, separators=(",", ":"))
    except OSError as e:
        raise SimError(f"{tp}: cannot write the ground truth: {e.strerror or e}") from None
    return truth
