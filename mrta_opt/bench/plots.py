"""Report figures (matplotlib, Agg): each function returns PNG bytes. Solvers keep one colour
across every figure and appear best first (by median gap)."""

from __future__ import annotations

import io
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")  # reports are written headless (CI, servers); never open a window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mrta_opt.instance import Instance  # noqa: E402


def solver_colours(solvers: Sequence[str]) -> dict[str, Any]:
    """A fixed colour per solver name (sorted, so the same solver gets the same colour in
    every figure of a report)."""
    palette = list(plt.get_cmap("tab10").colors) + list(_EXTRA)
    return {s: palette[i % len(palette)] for i, s in enumerate(sorted(solvers))}


#: Beyond tab10: dark, saturated colours that stay distinct from it (no light/dark pairs).
_EXTRA = ("#000000", "#e6ab02", "#1b9e77", "#a6761d", "#666666", "#7570b3", "#e7298a", "#66a61e")


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def gap_plot(rows: Sequence[dict[str, Any]], order: Sequence[str], colours: dict[str, Any]) -> bytes:
    """Left: gap distribution per solver (best on top). Right: median gap per size."""
    per = {s: [100 * r["gap"] for r in rows if r["solver"] == s and r["gap"] is not None] for s in order}
    shown = [s for s in order if per[s]]
    sizes = sorted({r["n"] for r in rows if r["gap"] is not None})
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, max(3.0, 0.45 * len(shown) + 1.5)),
                                   gridspec_kw={"width_ratios": [1, 1.3]}, layout="constrained")
    if shown:
        data = [per[s] for s in reversed(shown)]
        bp = ax1.boxplot(data, orientation="horizontal", patch_artist=True, widths=0.6)
        ax1.set_yticks(range(1, len(shown) + 1), list(reversed(shown)))
        for patch, s in zip(bp["boxes"], reversed(shown)):
            patch.set_facecolor(colours[s])
            patch.set_alpha(0.75)
    ax1.set_xlabel("optimality gap to reference (%)")
    ax1.set_title("Gap per solver (best first, top)")
    ax1.grid(axis="x", alpha=0.3)
    width = 0.8 / max(1, len(shown))
    x = np.arange(len(sizes))
    for i, s in enumerate(shown):
        med = [np.median([100 * r["gap"] for r in rows if r["solver"] == s and r["n"] == n and r["gap"] is not None])
               if any(r["solver"] == s and r["n"] == n and r["gap"] is not None for r in rows) else np.nan
               for n in sizes]
        ax2.bar(x + (i - (len(shown) - 1) / 2) * width, med, width, color=colours[s], label=s)
    ax2.set_xticks(x, [f"n={n}" for n in sizes])
    ax2.set_xlabel("instance size (tasks)")
    ax2.set_ylabel("median gap (%)")
    ax2.set_title("Median gap by size")
    ax2.grid(axis="y", alpha=0.3)
    if shown:
        ax2.legend(fontsize=8, ncols=2)
    return _png(fig)


def latency_plot(table: Sequence[dict[str, Any]], order: Sequence[str], colours: dict[str, Any]) -> bytes:
    """Median wall time per solve vs n (log scale), whiskers to p95."""
    fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
    for s in order:
        rs = sorted((e for e in table if e["solver"] == s), key=lambda e: e["n"])
        if not rs:
            continue
        n = [e["n"] for e in rs]
        p50 = np.array([e["p50"] for e in rs])
        p95 = np.array([e["p95"] for e in rs])
        ax.errorbar(n, p50, yerr=[np.zeros_like(p50), p95 - p50], marker="o", capsize=3,
                    color=colours[s], label=s)
    ax.set_yscale("log")
    ax.set_xlabel("tasks n")
    ax.set_ylabel("wall time per solve (s), p50 with p95 whisker")
    ax.set_title("Latency vs instance size")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, ncols=2)
    return _png(fig)


def anytime_plot(rows: Sequence[dict[str, Any]], order: Sequence[str], colours: dict[str, Any],
                 instance_name: str, reference: float | None) -> bytes:
    """Best objective so far vs time for each solver on one instance (lowest seed)."""
    fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
    for s in order:
        rs = sorted((r for r in rows if r["solver"] == s and r["status"] == "ok" and r["feasible"]),
                    key=lambda r: r["seed"])
        if not rs:
            continue
        r = rs[0]
        pts = [(t, v) for t, v in (r["trace"] or [])]
        end = max(r["runtime"] or 0.0, pts[-1][0] if pts else 0.0, 1e-3)
        if not pts:
            pts = [(end, r["objective"])]
        ts = [max(t, 1e-3) for t, _ in pts] + [end]
        vs = [v for _, v in pts] + [pts[-1][1]]
        ax.step(ts, vs, where="post", color=colours[s], label=s, lw=1.8)
        ax.plot(ts[0], vs[0], "o", color=colours[s], ms=4)
    if reference is not None:
        ax.axhline(reference, color="black", ls="--", lw=1, label="reference")
    ax.set_xscale("log")
    ax.set_xlabel("time since solve start (s, log scale)")
    ax.set_ylabel("best objective so far (eq. 4, higher is better)")
    ax.set_title(f"Anytime curves on {instance_name}")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, ncols=2)
    return _png(fig)


def routes_plot(inst: Instance, runs: Sequence[dict[str, Any]], order: Sequence[str]) -> bytes:
    """One map per solver of its plan on ``inst`` (robots squares, tasks dots sized by reward)."""
    shown = []
    for s in order:
        mine = sorted((x for x in runs if x["solver"] == s and x["routes"] is not None), key=lambda x: x["seed"])
        if mine:
            shown.append((s, mine[0]))
    cols = min(3, max(1, len(shown)))
    rows_n = max(1, -(-len(shown) // cols))
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.2 * cols, 4.0 * rows_n), squeeze=False,
                             layout="constrained")
    robot_cmap = plt.get_cmap("tab20")
    rsize = 20 + 80 * (inst.reward / max(1e-9, float(inst.reward.max()))) if inst.n else []
    for ax, (s, run) in zip(axes.flat, shown):
        ax.scatter(inst.task_pos[:, 0], inst.task_pos[:, 1], s=rsize, c="lightgrey", edgecolors="grey",
                   zorder=2)
        for i, rid in enumerate(inst.robot_ids):
            tasks = [inst.task_index(t) for t in run["routes"].get(rid, [])]
            colour = robot_cmap(i % 20)
            ax.scatter(*inst.robot_pos[i], marker="s", s=45, color=colour, edgecolors="black", zorder=4)
            if not tasks:
                continue
            path = [inst.robot_pos[i]] + [inst.task_pos[j] for j in tasks]
            if inst.return_to_start:
                path.append(inst.robot_pos[i])
            xy = np.array(path)
            ax.plot(xy[:, 0], xy[:, 1], "-", color=colour, lw=1.4, zorder=3)
            ax.scatter(inst.task_pos[tasks, 0], inst.task_pos[tasks, 1], s=rsize[tasks], color=colour, zorder=3)
        gap_txt = f", gap {100 * run['gap']:.2f}%" if run.get("gap") is not None else ""
        ax.set_title(f"{s}: {run['objective']:.4g}{gap_txt}", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (map units)", fontsize=7)
        ax.set_ylabel("y (map units)", fontsize=7)
    for ax in list(axes.flat)[len(shown):]:
        ax.axis("off")
    fig.suptitle(f"Plans on {inst.name} (n={inst.n}, m={inst.m}); squares = robots, dot size = reward")
    return _png(fig)



def timeline_plot(episodes: Sequence[tuple[str, Sequence[dict[str, Any]]]], instance_name: str) -> bytes:
    """Robots' activity over one episode per policy: a bar from deployment to retirement
    (or the episode's end), a dot per completed task, a cross where a robot ran out of
    resources. ``episodes``: (policy, event log) pairs (mrta_opt.dynamic.record events)."""
    fig, axes = plt.subplots(len(episodes), 1, figsize=(10, 1.2 + 2.2 * len(episodes)), squeeze=False,
                             sharex=True)
    for ax, (policy, events) in zip(axes[:, 0], episodes):
        end = max((float(e.get("time", 0.0)) for e in events), default=0.0)
        start: dict[str, float] = {}
        stop: dict[str, float] = {}
        done: dict[str, list[float]] = {}
        exhausted: dict[str, float] = {}
        for e in events:
            rid, t = e.get("robot"), float(e.get("time", 0.0))
            if rid is None:
                continue
            if e["type"] == "deploy":
                start.setdefault(rid, t)
            elif e["type"] == "complete":
                done.setdefault(rid, []).append(t)
            elif e["type"] in ("retire", "exhausted") and rid in start:
                stop.setdefault(rid, t)
                if e["type"] == "exhausted":
                    exhausted[rid] = t
        robots = sorted(start, key=lambda r: (start[r], r))
        for y, rid in enumerate(robots):
            t0 = start[rid]
            ax.barh(y, stop.get(rid, end) - t0, left=t0, height=0.5, color="#9ecae1")
            ax.plot(done.get(rid, []), [y] * len(done.get(rid, [])), "o", ms=3, color="#08519c")
            if rid in exhausted:
                ax.plot([exhausted[rid]], [y], "x", color="#cb181d")
        ax.set_yticks(range(len(robots)), robots, fontsize=7)
        n_done = sum(len(v) for v in done.values())
        ax.set_title(f"{policy}: {len(robots)} robots deployed, {n_done} tasks completed", fontsize=9)
        ax.set_ylabel("robot")
        ax.grid(axis="x", alpha=0.3)
    axes[-1, 0].set_xlabel("simulated time (time units)")
    fig.suptitle(f"Robot activity on {instance_name} (bar: deployed; dot: task completed; x: exhausted)",
                 fontsize=10)
    fig.tight_layout()
    return _png(fig)
