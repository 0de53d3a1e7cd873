"""A top view of the pose track in the spirit of the paper's Fig. 8.

Left: the rig seen from above — the body origin's track and, at a few evenly spaced good poses,
the LEDs (one colour per ID) joined in ID order, with the heading (body x). Coordinates are the
level frame of an upward-looking camera: north = camera x, east = -camera y (``R_LEVEL``).
Right: yaw and altitude over time (the truth too, when given).
"""

from __future__ import annotations

import numpy as np

from .layout import Layout
from .solve import GOOD, R_LEVEL, Pose

COLOURS = ("tab:red", "tab:green", "tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:gray")


def plot_pose_track(poses: list[Pose], layout: Layout, path, title: str = "", snapshots: int = 6,
                    truth: dict | None = None) -> None:
    from npulse.host.extras import pyplot

    plt = pyplot("npulse pose --plot")

    good = [p for p in poses if p.status in GOOD]
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5.2), gridspec_kw={"width_ratios": [1.1, 1]})
    if not good:
        ax.text(0.5, 0.5, "no good pose", ha="center", va="center", transform=ax.transAxes)
    else:
        C = np.array([R_LEVEL.T @ p.t for p in good])  # (north, east, down)
        ax.plot(C[:, 1], C[:, 0], "-", color="0.6", lw=1, zorder=1, label="body origin")
        ax.scatter(C[:, 1], C[:, 0], c=[p.t_us * 1e-6 for p in good], cmap="viridis", s=8, zorder=2)
        tg = np.array([p.t_us for p in good], dtype=np.float64)
        want = np.linspace(tg[0], tg[-1], max(1, snapshots))
        pick = np.unique([int(np.argmin(np.abs(tg - w))) for w in want])
        for i in pick:
            p = good[i]
            leds = np.array([R_LEVEL.T @ (p.R @ q + p.t) for q in layout.points])
            ring = np.vstack([leds, leds[:1]])
            ax.plot(ring[:, 1], ring[:, 0], "-", color="k", lw=0.8, zorder=3)
            for k, (led, q) in enumerate(zip(layout.ids, leds)):
                ax.scatter(q[1], q[0], color=COLOURS[k % len(COLOURS)], s=28, zorder=4,
                           label=f"LED {led}" if i == pick[0] else None)
            fwd = R_LEVEL.T @ (p.R @ np.array([0.25, 0.0, 0.0]))
            o = C[i]
            ax.annotate("", xy=(o[1] + fwd[1], o[0] + fwd[0]), xytext=(o[1], o[0]),
                        arrowprops=dict(arrowstyle="->", color="k", lw=1), zorder=5)
            ax.text(o[1], o[0] - 0.12, f"{p.t_us * 1e-6:.1f} s", fontsize=7, ha="center", va="top")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=7, loc="best")
    ax.set_xlabel("east (m)  [= -camera y]")
    ax.set_ylabel("north (m)  [= camera x]")
    ax.set_title("top view" + (f": {title}" if title else ""), fontsize=10)
    ax.grid(alpha=0.3)

    if good:
        t = np.array([p.t_us * 1e-6 for p in good])
        yaw = np.degrees(np.unwrap(np.radians([p.angles()[2] for p in good])))
        alt = np.array([p.t[2] for p in good])
        ax2.plot(t, yaw, "o", ms=3, color="tab:blue", label="yaw (PnP)")
        ax3 = ax2.twinx()
        ax3.plot(t, alt, "s", ms=3, color="tab:red", label="altitude (PnP)")
        if truth is not None:
            s = truth["samples"]
            tt = np.asarray(s["t_us"]) * 1e-6
            ty = np.degrees(np.unwrap(np.asarray(s["rpy_rad"])[:, 2]))
            ty += 360.0 * np.round((np.interp(t[0], tt, ty) - yaw[0]) / 360.0) * -1
            ax2.plot(tt, ty, "-", lw=0.8, color="tab:blue", alpha=0.6, label="yaw (truth)")
            ax3.plot(tt, np.asarray(s["position_m"])[:, 2], "-", lw=0.8, color="tab:red", alpha=0.6,
                     label="altitude (truth)")
        ax3.set_ylabel("altitude (m)", color="tab:red")
        d = yaw[-1] - yaw[0]
        ax2.set_title(f"Δψ = {d:.1f}°, mean altitude {alt.mean():.2f} m ({len(good)} poses)", fontsize=10)
        h1, l1 = ax2.get_legend_handles_labels()
        h2, l2 = ax3.get_legend_handles_labels()
        ax2.legend(h1 + h2, l1 + l2, fontsize=7, loc="best")
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("yaw (deg)", color="tab:blue")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
