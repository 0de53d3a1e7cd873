"""``npulse figures fig3|fig4|fig7|goodput -o FILE.png [--csv FILE.csv]``: the paper's protocol figures.

fig3: the pulse trains of "HELLO" under fixed and dynamic N-pulse, drawn from the timeline itself.
fig4: total transmission time vs number of symbols N for the three schemes (closed forms).
goodput: payload bits/s and latency per value against t_p and distance, per mode (issue 14,
host/goodput.py: the rule for the information per value, the airtime, the MAR >= 99.9 % target).
"""

from __future__ import annotations

import csv
import numpy as np

from npulse.data import resolve
from npulse.protocol import closed_forms as cf
from npulse.protocol import messages
from npulse.protocol.codebook import load_codebook
from npulse.protocol.errors import NpulseError
from npulse.protocol.generated import HelloCodec
from npulse.protocol.timeline import build_timeline

from .output import check_output_file

FIGURES = ("fig3", "fig4", "fig7", "goodput")


def register(sub) -> None:
    p = sub.add_parser("figures", help="draw the paper's figures (fig3, fig4, fig7) and the goodput curve")
    p.add_argument("figure", choices=FIGURES)
    p.add_argument("-o", "--output", required=True, metavar="FILE.png")
    p.add_argument("--csv", metavar="FILE.csv", help="also write the numbers behind the figure")
    p.add_argument("--codebook", metavar="FILE", help="fig3: codebook (default: the generated codec of codebooks/examples/hello.yaml)")
    p.add_argument("--message", default="HELLO", help="fig3: the message (default HELLO)")
    p.add_argument("--t-p-us", type=int, default=2000, help="fig4: pulse period (default 2000)")
    p.add_argument("--b-periods", type=int, default=5, help="fig4: B in pulse periods (default 5)")
    p.add_argument("--f", type=float, default=0.2, help="fig4: fraction of frequent symbols (default 0.2)")
    p.add_argument("--q", type=float, default=0.8, help="fig4: their share of occurrences (default 0.8)")
    p.add_argument("--seeds", type=int, default=2, help="fig7: seeds per distance (default 2)")
    p.add_argument("--duration", type=float, default=7.0, help="fig7: simulated seconds per run (default 7)")
    p.add_argument("--distances", default=None, help="fig7: comma-separated distances in m (default 2, 2.5, .., 15)")
    p.add_argument("--data", metavar="FILE.csv", help="fig7: redraw from the numbers of an earlier --csv "
                   "(distance_m,SAR,SAR_std,MAR,MAR_std) instead of simulating")
    g = p.add_argument_group("goodput (simulated: keep a run small with --seeds, --readings, the point lists)")
    g.add_argument("--seed-base", type=int, default=1000, help="goodput: first seed (default 1000)")
    g.add_argument("--periods-us", default="2000,1000,500,250,100",
                   help="goodput: pulse periods t_p in us (codebook paper-90 at 2000, else paper-90-tp{T}us)")
    g.add_argument("--modes", default="1,2", help="goodput: modes (default 1,2)")
    g.add_argument("--lab-distances", default="2,6,10,15", help="goodput: lab panel distances in m ('' for none)")
    g.add_argument("--uav-distances", default="20,40,60", help="goodput: UAV altitudes in m ('' for none)")
    g.add_argument("--readings", type=int, default=2, help="goodput: readings per run (one every 30 G_T; default 2)")
    g.add_argument("--sensor-preset", default="fast", help="goodput: simulator sensor bias preset (default fast; "
                   "'none': each scenario's own)")
    g.add_argument("--checked", action="store_true", help="goodput: the checked framing's codebooks "
                   "(paper-90-checked, codebooks/fast/paper-90-checked-tp100us.yaml)")
    g.add_argument("--jobs", type=int, default=1, help="goodput: runs in parallel (host/sweep.py)")
    g.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None, help="goodput: a Dask scheduler")
    p.set_defaults(func=run)


def _numbers(text: str, what: str, kind=float) -> list:
    try:
        return [kind(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise NpulseError(f"{what} {text!r}: expected comma-separated numbers") from None


def _goodput(args, plt):
    """The goodput figure: (rows for the CSV, header, figure)."""
    import sys

    from npulse.host import goodput as G

    from .sweep import fmt_eta

    if args.seeds < 1 or args.readings < 1 or args.jobs < 1:
        raise NpulseError("--seeds, --readings and --jobs must be >= 1")
    periods = _numbers(args.periods_us, "--periods-us", int)
    modes = _numbers(args.modes, "--modes", int)
    if not periods or any(t <= 0 for t in periods) or not modes or set(modes) - {1, 2}:
        raise NpulseError("--periods-us needs positive periods and --modes 1 and/or 2")
    dists = [("lab", d) for d in _numbers(args.lab_distances, "--lab-distances")]
    dists += [("uav", d) for d in _numbers(args.uav_distances, "--uav-distances")]
    if not dists:
        raise NpulseError("name at least one distance (--lab-distances, --uav-distances)")
    for t in periods:  # every codebook before any run (file:line on a bad one)
        if t != 2000 or args.checked:
            load_codebook(resolve("codebook", G.codebook_name(t, args.checked)))
    preset = None if args.sensor_preset in (None, "", "none") else args.sensor_preset
    if preset:
        from .sim.presets import preset_overrides

        preset_overrides(preset)
    points = [G.Point(rig, m, d, t, G.codebook_name(t, args.checked)) for rig, d in dists for m in modes
              for t in periods]
    seeds = list(range(args.seed_base, args.seed_base + args.seeds))

    def progress(r, done, total, eta_s):
        p = r["point"]
        print(f"  {p.rig} {p.distance_m:g} m mode {p.mode} t_p {p.t_p_us} us seed {r['seed']}: "
              f"{r['messages_ok']}/{r['messages_sent']} ok, wrong_ok {r['wrong_ok']}  [{done}/{total}, "
              f"ETA {fmt_eta(eta_s)}]", file=sys.stderr)

    rows = G.sweep(points, seeds, args.readings, preset, args.jobs, args.scheduler, progress)
    fig, axes = plt.subplots(1, 3, figsize=(16, 5))
    styles = {("lab", 1): ("tab:blue", "o"), ("lab", 2): ("tab:cyan", "s"), ("uav", 1): ("tab:red", "^"),
              ("uav", 2): ("tab:orange", "D")}
    for (rig, d) in dists:
        for m in modes:
            sel = sorted((r for r in rows if r["rig"] == rig and r["distance_m"] == d and r["mode"] == m),
                         key=lambda r: r["t_p_us"])
            colour, mk = styles[(rig, m)]
            xs = [r["t_p_us"] for r in sel]
            axes[0].plot(xs, [r["goodput_bps"] for r in sel], "-", color=colour, alpha=0.5, lw=1)
            for r in sel:
                axes[0].plot(r["t_p_us"], r["goodput_bps"], mk, color=colour,
                             mfc=colour if r["meets"] else "none", ms=6)
            axes[2].plot(xs, [r["latency_ms_median"] for r in sel], mk + "-", color=colour, alpha=0.7, ms=4,
                         label=f"{rig} {d:g} m, mode {m}")
    for t in periods:
        for rig in ("lab", "uav"):
            for m in modes:
                sel = sorted((r for r in rows if r["rig"] == rig and r["t_p_us"] == t and r["mode"] == m),
                             key=lambda r: r["distance_m"])
                if not sel:
                    continue
                colour, mk = styles[(rig, m)]
                axes[1].plot([r["distance_m"] for r in sel], [r["goodput_bps"] for r in sel], "-", color=colour,
                             alpha=0.3 + 0.7 * (2000 - min(t, 2000)) / 2000, lw=1)
                for r in sel:
                    axes[1].plot(r["distance_m"], r["goodput_bps"], mk, color=colour, ms=5,
                                 mfc=colour if r["meets"] else "none")
                axes[1].annotate(f"{t} us", (sel[-1]["distance_m"], sel[-1]["goodput_bps"]), fontsize=6)
    for m, bps in G.PAPER_POINT.items():
        if m in modes:
            axes[0].plot(2000, bps, "k*", ms=12, label=f"paper's link, mode {m}: {bps:g} b/s (issue 14)")
    for ax in axes[:2]:
        for label, bps in G.ANCHORS:
            ax.axhline(bps, color="grey", ls=":", lw=1)
            ax.text(ax.get_xlim()[0] if ax is axes[1] else max(periods), bps * 1.08, label, fontsize=7,
                    color="grey")
        ax.set_yscale("log")
        ax.set_ylabel("payload goodput (bits/s)")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_xscale("log")
    axes[0].invert_xaxis()
    axes[0].set_xlabel("pulse period t_p (us)")
    axes[0].set_title("goodput vs t_p (filled: MAR >= 99.9 % and no lie)", fontsize=9)
    axes[0].legend(fontsize=7, loc="upper left")
    axes[1].set_xlabel("distance (m): lab panel 2-15, UAV altitude 20-60")
    axes[1].set_title("goodput vs distance, one line per t_p", fontsize=9)
    axes[2].set_xscale("log")
    axes[2].set_yscale("log")
    axes[2].invert_xaxis()
    axes[2].set_xlabel("pulse period t_p (us)")
    axes[2].set_ylabel("latency per value, median (ms)")
    axes[2].axhline(100, color="grey", ls=":", lw=1)
    axes[2].set_title("latency: transmission start -> ok message", fontsize=9)
    axes[2].legend(fontsize=6)
    axes[2].grid(alpha=0.3, which="both")
    fig.suptitle(f"Goodput ({G.BITS_PER_VALUE:.2f} bits per float5 value), seeds {seeds[0]}..{seeds[-1]}, "
                 f"{args.readings} readings per run, sensor preset {preset or 'per scenario'}", fontsize=10)
    header = tuple(rows[0].keys())
    return [tuple(r[k] for k in header) for r in rows], header, fig


def _pyplot():
    from .extras import pyplot

    return pyplot("npulse figures")


def fig4_table(t_p: int, B: int, f: float, q: float, n_max: int = 1000) -> dict[str, np.ndarray]:
    N = np.arange(0, n_max + 1)
    return {"N": N, "fixed_ms": cf.total_fixed_us(N, t_p) / 1000, "dynamic_ms": cf.total_dynamic_us(N, t_p, B) / 1000,
            "optimized_ms": cf.total_optimized_us(N, t_p, B, f, q) / 1000}


def paper_fig7_bins() -> list[tuple[float, float, tuple[float, float], tuple[float, float] | None]]:
    """The paper's outdoor accuracy by distance: its Table I rows (lo, hi, SAR, MAR), the only numbers
    of its Fig. 7 in our copy of the text (the figure's own points are not legible there)."""
    from npulse.host import evaluate as E

    out = []
    for row in E.TABLE1:
        if row.scenarios[0].startswith("outdoor-d"):
            ds = [float(s.removeprefix("outdoor-d")) for s in row.scenarios]
            lo = min(ds)
            hi = {2.0: 6.0, 6.0: 9.0, 9.0: 12.0}.get(lo, max(ds))
            out.append((lo, hi, row.paper_sar, row.paper_mar))
    return out


def _read_fig7_csv(path: str):
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            r = list(csv.reader(fh))
    except OSError as exc:
        raise NpulseError(f"--data {path}: cannot read: {exc.strerror or exc}") from None
    want = ["distance_m", "SAR", "SAR_std", "MAR", "MAR_std"]
    if not r or r[0] != want:
        raise NpulseError(f"{path}:1: expected the header {','.join(want)}")
    cols = [[], [], [], [], []]
    for i, line in enumerate(r[1:], start=2):
        try:
            vals = [float(v) for v in line]
        except ValueError:
            raise NpulseError(f"{path}:{i}: expected 5 numbers") from None
        if len(vals) != 5:
            raise NpulseError(f"{path}:{i}: expected 5 numbers, got {len(vals)}")
        for c, v in zip(cols, vals):
            c.append(v)
    if not cols[0]:
        raise NpulseError(f"{path}: no rows")
    return cols


def run(args) -> int:
    check_output_file(args.output, "-o")
    check_output_file(args.csv, "--csv")
    if args.data and args.figure != "fig7":
        raise NpulseError("--data is for fig7")
    plt = _pyplot()
    if args.figure == "goodput":
        rows, header, fig = _goodput(args, plt)
    elif args.figure == "fig4":
        table = fig4_table(args.t_p_us, args.b_periods * args.t_p_us, args.f, args.q)
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for ax, n_max in zip(axes, (1000, 50)):
            sel = table["N"] <= n_max
            # the full range in seconds (fixed reaches N^2 t_p = 2000 s), the zoom in ms; plain ticks, no offset
            k, unit = (1000.0, "s") if n_max > 100 else (1.0, "ms")
            ax.plot(table["N"][sel], table["fixed_ms"][sel] / k, "--", color="purple", label="fixed N-pulse")
            ax.plot(table["N"][sel], table["dynamic_ms"][sel] / k, "-", color="green", label="dynamic N-pulse")
            ax.plot(table["N"][sel], table["optimized_ms"][sel] / k, "-", color="orange", label="optimized dynamic N-pulse")
            ax.ticklabel_format(axis="y", style="plain", useOffset=False)
            ax.set_xlabel("number of symbols N")
            ax.set_ylabel(f"total transmission time ({unit})")
            ax.set_xlim(0, n_max)
            ax.grid(alpha=0.3)
        axes[0].set_title("N in [0, 1000]")
        axes[1].set_title("zoom: N in [0, 50]")
        axes[0].legend()
        fig.suptitle(f"Fig. 4: t_p = {args.t_p_us / 1000:g} ms, B = {args.b_periods} t_p, optimized f = {args.f}, q = {args.q}")
        rows = zip(*(table[k] for k in ("N", "fixed_ms", "dynamic_ms", "optimized_ms")))
        header = ("N", "fixed_ms", "dynamic_ms", "optimized_ms")
    elif args.figure == "fig7":
        from npulse.host import evaluate as E

        if args.data:
            dists, sar, sar_sd, mar, mar_sd = _read_fig7_csv(args.data)
            what = f"from {args.data}"
        else:
            dists = [2.0 + 0.5 * i for i in range(27)]
            if args.distances:
                try:
                    dists = [float(d) for d in args.distances.split(",")]
                except ValueError:
                    raise NpulseError(f"--distances {args.distances!r}: expected numbers like 2,2.5,15") from None
            sar, mar, sar_sd, mar_sd = [], [], [], []
            for d in dists:
                runs = [E.run_scenario(f"outdoor-d{d:g}", seed, args.duration) for seed in range(args.seeds)]
                (a, sa), (b, sb) = E.mean_std([r.score.sar for r in runs]), E.mean_std([r.score.mar for r in runs])
                sar.append(a), sar_sd.append(sa), mar.append(b), mar_sd.append(sb)
                print(f"  d = {d:g} m: SAR {a:.2f} ± {sa:.2f} %, MAR {b:.2f} ± {sb:.2f} %")
            what = f"seeds 0..{args.seeds - 1}, {args.duration:g} s each"
        # one panel per measure, so that SAR and MAR never hide each other; the paper's Table I outdoor
        # rows (mean ± std over each distance bin) beside our simulated points
        bins = paper_fig7_bins()
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        lows = []
        for ax, name, ys, sds, colour, k in ((axes[0], "MAR", mar, mar_sd, "purple", 3), (axes[1], "SAR", sar, sar_sd,
                                                                                          "green", 2)):
            ax.errorbar(dists, ys, yerr=sds, color=colour, marker="o", ms=4, capsize=2, lw=1,
                        label=f"{name}, ours (simulated)")
            first = True
            for lo, hi, psar, pmar in bins:
                p = pmar if name == "MAR" else psar
                if p is None:
                    ax.text((lo + hi) / 2, 101.2, "paper: n/a", ha="center", fontsize=7, color="black")
                    continue
                ax.fill_between([lo, hi], p[0] - p[1], p[0] + p[1], color="black", alpha=0.12, lw=0)
                ax.plot([lo, hi], [p[0], p[0]], color="black", lw=2, label=f"{name}, paper (Table I bins)" if first else None)
                first = False
                lows.append(p[0] - p[1])
            lows += [y - s for y, s in zip(ys, sds)]
            ax.set_ylabel(f"{name} (%)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, loc="lower left")
        lo_y = min(80.0, min(lows) - 3)
        for ax in axes:
            ax.set_ylim(lo_y, 103)
        axes[1].set_xlabel("distance d (m)")
        axes[0].set_title(f"Fig. 7: accuracy vs distance, outdoor-d* scenarios ({what})", fontsize=10)
        rows = zip(dists, sar, sar_sd, mar, mar_sd)
        header = ("distance_m", "SAR", "SAR_std", "MAR", "MAR_std")
    else:
        cb = load_codebook(resolve("codebook", args.codebook)) if args.codebook else HelloCodec.codebook()
        tr = messages.offline(cb, [args.message])
        fig, axes = plt.subplots(2, 1, figsize=(11, 4.5), sharex=True)
        rows, header = [], ("scheme", "edge", "t_ms", "level")
        end = 0
        for ax, scheme in zip(axes, ("fixed", "dynamic")):
            tl = build_timeline(cb, [tr], scheme, redundancy=1)
            edges = tl.edges[0]
            copy = tl.copies[0]
            t = np.concatenate(([0], np.repeat(edges, 2), [copy.start_us + copy.slot_us])) / 1000
            level = np.concatenate(([0, 0], np.tile([1, 1, 0, 0], len(edges) // 2)))[: len(t)]
            ax.plot(t, level, drawstyle="default", color="tab:blue")
            x = copy.start_us
            for name in copy.symbols:
                ax.text(x / 1000, 1.12, name, fontsize=9)
                x += (cb.frame_periods * cb.link.t_p) if scheme == "fixed" else cb.symbol(name).pulses * cb.link.t_p + cb.link.B
            ax.set_ylim(-0.1, 1.35)
            ax.set_yticks([0, 1], ["OFF", "ON"])
            pulses = sum(cb.symbol(n).pulses for n in copy.symbols)
            desc = (f"{len(copy.symbols)} frames x {cb.frame_periods} t_p" if scheme == "fixed"
                    else f"{pulses} t_p + {len(copy.symbols)}B")
            ax.set_title(f"{scheme} N-pulse: {args.message!r} = {desc} = {copy.slot_us / 1000:g} ms", fontsize=10)
            end = max(end, copy.slot_us)
            rows += [(scheme, i, e / 1000, 1 - i % 2) for i, e in enumerate(edges.tolist())]
        axes[1].set_xlabel("time (ms)")
        axes[1].set_xlim(0, end / 1000)
        fig.suptitle(f"Fig. 3: codebook {cb.name}")
    fig.tight_layout()
    fig.savefig(args.output, dpi=120)
    plt.close(fig)
    print(f"wrote {args.output}")
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            w.writerows(rows)
        print(f"wrote {args.csv}")
    return 0
