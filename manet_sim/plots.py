"""Figures of one run, after the paper's Figs. 6–11 (matplotlib, PNG).

Computing lives in ``metrics``; this module only draws. matplotlib is
imported inside the functions, with the non-interactive Agg backend, so
that nothing else in the package needs it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .metrics import broken_chains, disconnected
from .trace import NO_LAYER, Trace

FIGURES = ("trajectories.png", "layers.png", "distances.png", "connectivity.png")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _colors(n: int):
    plt = _pyplot()
    cmap = plt.get_cmap("tab10" if n <= 10 else "tab20")
    return [cmap(i % cmap.N) for i in range(n)]


def _finish(fig, ax, path: Path, title: str, n: int, legend: str | None = "best") -> None:
    """What every figure ends with: grid, title, legend, file."""
    plt = _pyplot()
    ax.grid(alpha=0.3)
    ax.set_title(title)
    if legend:
        ax.legend(fontsize=7, loc=legend, ncol=2 if n > 8 else 1)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_trajectories(trace: Trace, path: Path, title: str) -> None:
    """The paths the robots took, starts (circles) to goals (crosses)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 6))
    for i, (rid, c) in enumerate(zip(trace.ids, _colors(len(trace.ids)))):
        xy = trace.pos[:, i]
        ax.plot(xy[:, 0], xy[:, 1], color=c, lw=1.5, label=f"Robot {rid}")
        ax.plot(*xy[0], "o", color=c, ms=5)
        ax.plot(*trace.goal[i], "x", color=c, ms=8, mew=2)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    _finish(fig, ax, path, f"{title}: trajectories (o start, x goal)", len(trace.ids))


def plot_layers(trace: Trace, path: Path, title: str) -> None:
    """Each robot's routing layer over time; N means outside radio coverage:
    no access chain to the leader (a robot in a part of the team that is cut
    off and has elected a leader of its own is drawn there too)."""
    plt = _pyplot()
    n = len(trace.ids)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    layer = trace.layer.copy()
    if np.all(layer == NO_LAYER):
        ax.text(0.5, 0.5, "no routing state in this run", ha="center", transform=ax.transAxes)
    else:
        cut = broken_chains(trace)
        cut[np.arange(len(trace.t)), trace.leader] = False
        layer[cut] = n
    for i, (rid, c) in enumerate(zip(trace.ids, _colors(n))):
        offset = (i - (n - 1) / 2) * 0.03  # keep equal layers apart
        ax.step(trace.t, layer[:, i] + offset, where="post", color=c, lw=1.4,
                label=f"Robot {rid}")
    ax.axhline(n, color="k", ls="--", lw=1)
    ax.text(trace.t[0], n + 0.15, "Outside radio coverage", fontsize=8, va="bottom")
    ax.set_ylim(-0.5, n + 1)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("Layer")
    _finish(fig, ax, path, f"{title}: logical layers of the network graph", n, "center right")


def plot_distances(trace: Trace, path: Path, title: str) -> None:
    """Distances between robots over time with the collision line R_i + R_j
    (every pair for up to six robots, else each robot's nearest neighbour)."""
    plt = _pyplot()
    n = len(trace.ids)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    diff = trace.pos[:, :, None, :] - trace.pos[:, None, :, :]
    dist = np.linalg.norm(diff, axis=3)  # (K, N, N)
    if n <= 6:
        for (i, j), c in zip([(i, j) for i in range(n) for j in range(i + 1, n)],
                             _colors(n * (n - 1) // 2)):
            ax.plot(trace.t, dist[:, i, j], color=c, lw=1.2,
                    label=f"Robots {trace.ids[i]}-{trace.ids[j]}")
    else:
        dist[:, np.arange(n), np.arange(n)] = np.inf
        for i, c in zip(range(n), _colors(n)):
            ax.plot(trace.t, dist[:, i].min(axis=1), color=c, lw=1, label=f"Robot {trace.ids[i]}")
    safe = float((trace.radius[:, None] + trace.radius[None, :]).min()) if n > 1 else 0.0
    ax.axhline(safe, color="k", lw=1.5)
    ax.text(trace.t[-1], safe, f" {safe:.2f} m", va="center", fontsize=8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance (m)" if n <= 6 else "distance to nearest robot (m)")
    ax.set_ylim(bottom=0)
    _finish(fig, ax, path, f"{title}: distance between robots (black: R_i + R_j)", n)


def plot_connectivity(trace: Trace, path: Path, title: str) -> None:
    """Per robot: when it had no path to the leader in the true unit-disk
    graph (red) and when it was down (grey)."""
    plt = _pyplot()
    n = len(trace.ids)
    cut = disconnected(trace)
    step = float(np.median(np.diff(trace.t))) if len(trace.t) > 1 else 0.05
    fig, ax = plt.subplots(figsize=(8, 0.45 * n + 1.5))
    for i in range(n):
        for mask, color in ((~trace.alive[:, i], "0.6"), (cut[:, i] & trace.alive[:, i], "tab:red")):
            starts = trace.t[mask]
            if len(starts):
                ax.broken_barh([(t, step) for t in starts], (i - 0.35, 0.7), color=color, lw=0)
    if not (cut & trace.alive).any() and trace.alive.all():
        ax.text(0.5, 0.5, "every robot had a path to the leader throughout", ha="center",
                va="center", transform=ax.transAxes, fontsize=9, color="0.4")
    leader_rows = [int(k) for k in np.unique(trace.leader)]
    ax.set_yticks(range(n))
    ax.set_yticklabels([f"{rid}{' (leader)' if i in leader_rows else ''}"
                        for i, rid in enumerate(trace.ids)], fontsize=8)
    ax.set_xlim(trace.t[0], trace.t[-1] + step)
    ax.set_ylim(-0.6, n - 0.4)
    ax.invert_yaxis()
    ax.set_xlabel("time (s)")
    ax.set_ylabel("robot")
    _finish(fig, ax, path, f"{title}: no path to the leader (red), down (grey)", n, legend=None)


def write_figures(trace: Trace, out: Path, title: str) -> list[Path]:
    """All four figures of a run, into ``out``."""
    paths = [out / name for name in FIGURES]
    for draw, path in zip((plot_trajectories, plot_layers, plot_distances, plot_connectivity),
                          paths):
        draw(trace, path, title)
    return paths


def animate(trace: Trace, path: Path, title: str, frames: int = 120, fps: int = 12) -> Path:
    """An animated GIF of the mission: robots with their safety discs, radio
    links in range (grey), the access tree (blue, robot to access robot),
    goals (crosses). Pillow writes it; no ffmpeg needed."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.patches import Circle

    n = len(trace.ids)
    picks = np.unique(np.linspace(0, len(trace.t) - 1, min(frames, len(trace.t))).astype(int))
    pts = trace.pos.reshape(-1, 2)
    lo = np.minimum(pts.min(axis=0), trace.goal.min(axis=0)) - 1.0
    hi = np.maximum(pts.max(axis=0), trace.goal.max(axis=0)) + 1.0
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    colors = _colors(n)
    for i in range(n):
        ax.plot(*trace.goal[i], "x", color=colors[i], ms=7, mew=2)
    discs = [ax.add_patch(Circle((0, 0), trace.radius[i], color=colors[i], alpha=0.6))
             for i in range(n)]
    labels = [ax.text(0, 0, str(rid), fontsize=7, ha="center", va="center") for rid in trace.ids]
    links = ax.plot([], [], color="0.75", lw=0.7, zorder=0)[0]
    tree = ax.plot([], [], color="tab:blue", lw=1.8, zorder=1)[0]
    clock = ax.set_title(title)
    ax.text(0.01, 0.01, "grey: radio links in range   blue: access robot   x: goal",
            transform=ax.transAxes, fontsize=7, va="bottom")

    def segments(pairs, p):
        xs, ys = [], []
        for i, j in pairs:
            xs += [p[i, 0], p[j, 0], np.nan]
            ys += [p[i, 1], p[j, 1], np.nan]
        return xs, ys

    def draw(frame):
        k = picks[frame]
        p = trace.pos[k]
        for i in range(n):
            discs[i].center = p[i]
            discs[i].set_alpha(0.6 if trace.alive[k, i] else 0.15)
            labels[i].set_position(p[i])
        d = np.linalg.norm(p[:, None] - p[None], axis=2)
        lim = np.minimum(trace.comm_range[:, None], trace.comm_range[None, :])
        ok = (d <= lim) & trace.alive[k][:, None] & trace.alive[k][None, :]
        links.set_data(*segments([(i, j) for i in range(n) for j in range(i + 1, n) if ok[i, j]], p))
        tree.set_data(*segments([(i, int(a)) for i, a in enumerate(trace.access[k]) if a >= 0], p))
        clock.set_text(f"{title}   t = {trace.t[k]:5.2f} s")
        return [*discs, *labels, links, tree, clock]

    anim = FuncAnimation(fig, draw, frames=len(picks), blit=False)
    anim.save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path


# --- sweeps ---------------------------------------------------------------------

SWEEP_PANELS = (("travel_time_s", "travel time (s)", 1.0),
                ("comm_failure_pct", "comm failure (%)", 1.0),
                ("feasible", "feasible (%)", 100.0),
                ("min_distance_m", "min distance (m)", 1.0))


def _algorithm(record: dict) -> str:
    """A sweep record's algorithm (from its summary, or its overrides after an error)."""
    return ((record.get("summary") or {}).get("algorithm")
            or record.get("params", {}).get("algorithm", "?"))


def sweep_figures(records: list[dict], keys: list[str], out: Path) -> list[Path]:
    """One figure per swept parameter (besides ``algorithm``) with two or more
    values: each metric against it, one line per algorithm, mean and 95 %
    interval over every run at that value (seeds and the other parameters
    pooled): the t-interval, or for a share the Wilson interval, drawn by its
    own asymmetric bounds. Returns the files written."""
    from .sweep import metric_stats, metric_values

    plt = _pyplot()
    out.mkdir(parents=True, exist_ok=True)
    written = []
    algorithms = sorted({_algorithm(r) for r in records})
    for key in keys:
        if key == "algorithm":
            continue
        values = list(dict.fromkeys(r.get("params", {}).get(key) for r in records
                                    if not isinstance(r.get("params", {}).get(key), (dict, list))))
        if len(values) < 2:
            continue  # one value, or mappings (a whole delay model, say): no axis
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        if numeric:
            values.sort()
        xs = values if numeric else list(range(len(values)))
        fig, axes = plt.subplots(2, 2, figsize=(9, 6.5), sharex=True)
        for ax, (metric, label, scale) in zip(axes.flat, SWEEP_PANELS):
            for n, (algorithm, color) in enumerate(zip(algorithms, _colors(len(algorithms)))):
                mean, below, above, at = [], [], [], []
                for x, v in zip(xs, values):
                    group = [r for r in records if r.get("params", {}).get(key) == v
                             and _algorithm(r) == algorithm]
                    st = metric_stats(metric_values(group, metric), metric)
                    if st["mean"] is not None:
                        at.append(x)
                        mean.append(st["mean"] * scale)
                        if "low" in st:  # a share: the Wilson bounds, not centred on the mean
                            below.append(max(0.0, st["mean"] - st["low"]) * scale)
                            above.append(max(0.0, st["high"] - st["mean"]) * scale)
                        else:
                            below.append((st["ci95"] or 0.0) * scale)
                            above.append((st["ci95"] or 0.0) * scale)
                if at:
                    ax.errorbar(np.asarray(at, float) + 0.01 * n * (xs[-1] - xs[0] or 1), mean,
                                yerr=[below, above], marker="o", ms=4, capsize=3, color=color,
                                label=algorithm)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            if metric == "feasible":
                ax.set_ylim(-5, 105)
            if not numeric:
                ax.set_xticks(xs, [str(v) for v in values])
        for ax in axes[-1]:
            ax.set_xlabel(key)
        axes.flat[0].legend(fontsize=8)
        fig.suptitle(f"{len(records)} runs · mean and 95 % interval over the runs at each value")
        fig.tight_layout()
        path = out / f"{key}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
