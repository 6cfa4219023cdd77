"""Report figures (matplotlib, Agg). The ``*_figure`` functions return a Figure, which
:func:`encode` saves as PNG (embedded in index.html) and PDF (vector, for a paper);
``routes_plot`` and ``timeline_plot`` return PNG bytes directly.

House rules: solvers appear best first; one colour per registered solver, its variants told
apart by marker and line style; legends sit outside the axes; at most :data:`MAX_SERIES`
series share an axes (more are split into facets, by time limit first); task counts are
integers on every axis."""

from __future__ import annotations

import io
from typing import Any, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")  # reports are written headless (CI, servers); never open a window
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from mrta_opt.bench.labels import label_of  # noqa: E402
from mrta_opt.instance import Instance  # noqa: E402
from mrta_opt.plotting import draw_plan, style_map_axes  # noqa: E402


#: Series per axes before a figure is split into facets.
MAX_SERIES = 10
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "<", ">")
_LINESTYLES = ("-", "--", "-.", ":")
_HATCHES = ("", "//", "..", "xx", "\\\\", "++")


def plain(text: str) -> str:
    """``text`` drawn as it is: control characters shown as ``\\xNN``, ``$`` not read as
    mathtext (an instance name with two ``$`` would otherwise be parsed, or fail to)."""
    from mrta_opt.bench.tables import clean

    return clean(text).replace("$", r"\$")


def solver_colours(solvers: Sequence[str]) -> dict[str, Any]:
    """A fixed colour per solver name (sorted, so the same solver gets the same colour in
    every figure of a report)."""
    palette = list(plt.get_cmap("tab10").colors) + list(_EXTRA)
    return {s: palette[i % len(palette)] for i, s in enumerate(sorted(solvers))}


def solver_styles(order: Sequence[str], base_of: dict[str, str]) -> dict[str, dict[str, Any]]:
    """label -> colour (its registered solver's), marker and line style (its variant's)."""
    colours = solver_colours(sorted(set(base_of.get(s, s) for s in order)))
    seen: dict[str, int] = {}
    out = {}
    for s in sorted(order):
        base = base_of.get(s, s)
        i = seen.get(base, 0)
        seen[base] = i + 1
        out[s] = {
            "color": colours[base],
            "marker": _MARKERS[i % len(_MARKERS)],
            "linestyle": _LINESTYLES[i % len(_LINESTYLES)],
            "hatch": _HATCHES[i % len(_HATCHES)],
        }
    return out


def facets(
    order: Sequence[str], time_limit_of: dict[str, float] | None = None, max_series: int = MAX_SERIES
) -> list[tuple[str, list[str]]]:
    """Split ``order`` into (title, labels) groups of at most ``max_series``: by time limit when
    the labels run at several, then into balanced chunks in rank order."""
    order = list(order)
    groups: list[tuple[str, list[str]]]
    tls = {time_limit_of[s] for s in order} if time_limit_of and all(s in time_limit_of for s in order) else set()
    if len(tls) > 1 and len(order) > max_series:
        groups = [(f"time limit {t:g} s", [s for s in order if time_limit_of[s] == t]) for t in sorted(tls)]
    else:
        groups = [("", order)]
    out = []
    for title, labels in groups:
        k = max(1, -(-len(labels) // max_series))
        size = -(-len(labels) // k)
        for c in range(k):
            chunk = labels[c * size : (c + 1) * size]
            if chunk and k == 1:
                out.append((title, chunk))
            elif chunk:  # ranks in the set's ranking where the group is the whole order
                out.append(
                    (
                        f"{title}, part {c + 1} of {k}" if title else f"ranks {c * size + 1}-{c * size + len(chunk)}",
                        chunk,
                    )
                )
    return out


def legend_outside(ax, **kw) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(
            handles,
            labels,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            fontsize=8,
            frameon=False,
            borderaxespad=0.0,
            **kw,
        )


def integer_axis(axis, values: Sequence[int]) -> None:
    """Ticks at the task counts present (at most 12 of them), else integer ticks only."""
    vals = sorted(set(int(v) for v in values))
    span = (vals[-1] - vals[0]) if vals else 0
    crowded = any(b - a < span / 25 for a, b in zip(vals, vals[1:]))  # labels would overlap
    if 0 < len(vals) <= 12 and not crowded:
        axis.set_ticks(vals, [str(v) for v in vals])
        axis.set_minor_locator(matplotlib.ticker.NullLocator())
    else:
        axis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))


def encode(fig) -> dict[str, bytes]:
    """The figure as PNG (dpi 100) and PDF; closes it."""
    out = {}
    for fmt in ("png", "pdf"):
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=100, metadata={"CreationDate": None} if fmt == "pdf" else None)
        out[fmt] = buf.getvalue()
        fig.set_layout_engine("none")  # the layout is done: the PDF keeps the PNG's, at half the cost
    plt.close(fig)
    return out


#: Beyond tab10: dark, saturated colours that stay distinct from it (no light/dark pairs).
_EXTRA = ("#000000", "#e6ab02", "#1b9e77", "#a6761d", "#666666", "#7570b3", "#e7298a", "#66a61e")


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def gap_figure(
    rows: Sequence[Mapping[str, Any]],
    order: Sequence[str],
    styles: dict[str, dict[str, Any]],
    groups: Sequence[tuple[str, list[str]]],
    *,
    value: str = "gap",
    what: str = "optimality gap to reference",
    by: str = "n",
    by_label: str = "tasks n",
):
    """Per facet, left: the distribution of ``row[value]`` per solver (best on top); right: its
    median per ``by`` (task count, or instance)."""
    per = {s: [100 * r[value] for r in rows if label_of(r) == s and r.get(value) is not None] for s in order}
    groups = [(t, [s for s in g if per.get(s)]) for t, g in groups]
    groups = [(t, g) for t, g in groups if g] or [("", [])]
    keys = sorted({r[by] for r in rows if r.get(value) is not None})
    heights = [max(2.4, 0.32 * len(g) + 1.3) for _, g in groups]
    fig, axes = plt.subplots(
        len(groups),
        2,
        figsize=(13, sum(heights)),
        squeeze=False,
        layout="constrained",
        gridspec_kw={"width_ratios": [1, 1.3], "height_ratios": heights},
    )
    for (title, shown), (ax1, ax2) in zip(groups, axes):
        if shown:
            bp = ax1.boxplot(
                [per[s] for s in reversed(shown)],
                orientation="horizontal",
                patch_artist=True,
                widths=0.6,
                medianprops={"color": "black", "linewidth": 1.5},
            )
            ax1.set_yticks(range(1, len(shown) + 1), list(reversed(shown)), fontsize=8)
            for patch, s in zip(bp["boxes"], reversed(shown)):
                patch.set_facecolor(styles[s]["color"])
                patch.set_alpha(0.75)
        ax1.set_xlabel(f"{what} (%)")
        ax1.set_title(f"Per solver, best on top{': ' + title if title else ''}", fontsize=10)
        ax1.grid(axis="x", alpha=0.3)
        width = 0.8 / max(1, len(shown))
        x = np.arange(len(keys))
        # hatches only where one solver's variants share the axes (colour is per solver)
        hatch = len({styles[s]["color"] for s in shown}) < len(shown)
        for i, s in enumerate(shown):
            med = []
            for k in keys:
                v = [100 * r[value] for r in rows if label_of(r) == s and r[by] == k and r.get(value) is not None]
                med.append(float(np.median(v)) if v else np.nan)
            xs = x + (i - (len(shown) - 1) / 2) * width
            ax2.bar(
                xs,
                med,
                width,
                color=styles[s]["color"],
                hatch=styles[s].get("hatch", "") if hatch else None,
                edgecolor="white",
                linewidth=0.3,
                label=s,
            )
            zero = [k for k, v in enumerate(med) if v == v and abs(v) < 1e-9]
            if zero:  # a 0 % bar has no height: a thick line at 0 shows the solver is there
                ax2.hlines(
                    [0.0] * len(zero),
                    xs[zero] - width * 0.45,
                    xs[zero] + width * 0.45,
                    colors=[styles[s]["color"]],
                    linewidth=3.5,
                    zorder=3,
                )
        lo, hi = ax2.get_ylim()
        ax2.set_ylim(min(lo, -0.02 * max(hi, 1e-9)), hi)  # the 0 % lines clear of the axis
        ax2.set_xticks(x, [str(k) for k in keys], rotation=30 if len(keys) > 8 else 0, fontsize=8)
        ax2.set_xlabel(by_label)
        ax2.set_ylabel(f"median {what.split(' to ')[0]} (%)")
        ax2.set_title(f"Median by {by_label}{': ' + title if title else ''}", fontsize=10)
        ax2.grid(axis="y", alpha=0.3)
        legend_outside(ax2)
    return fig


def gap_plot(rows, order, colours) -> bytes:
    """PNG of :func:`gap_figure` with one facet per :data:`MAX_SERIES` solvers."""
    styles = {s: {"color": colours[s], "marker": "o", "linestyle": "-"} for s in order}
    return _png(gap_figure(rows, order, styles, facets(order)))


def _grid(n: int, width: float = 6.2, height: float = 3.8):
    cols = 1 if n == 1 else 2
    rows_n = -(-n // cols)
    fig, axes = plt.subplots(
        rows_n, cols, figsize=(width * cols + 2.5, height * rows_n), squeeze=False, layout="constrained"
    )
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    return fig, list(axes.flat)[:n]


def latency_figure(
    table: Sequence[Mapping[str, Any]], styles: dict[str, dict[str, Any]], groups: Sequence[tuple[str, list[str]]]
):
    """Median wall time per solve vs task count (log scale), whiskers to p95; one axes per facet."""
    fig, axes = _grid(len(groups))
    sizes = sorted({e["n"] for e in table})
    for ax, (title, labels) in zip(axes, groups):
        for s in labels:
            rs = sorted((e for e in table if e["solver"] == s), key=lambda e: e["n"])
            if not rs:
                continue
            n = [e["n"] for e in rs]
            p50 = np.array([max(e["p50"], 1e-6) for e in rs])
            p95 = np.array([max(e["p95"], 1e-6) for e in rs])
            st = styles[s]
            ax.errorbar(
                n,
                p50,
                yerr=[np.zeros_like(p50), np.maximum(p95 - p50, 0)],
                marker=st["marker"],
                linestyle=st["linestyle"],
                capsize=3,
                color=st["color"],
                label=s,
                ms=4,
            )
        _time_scale(ax, [max(e[k], 1e-6) for e in table if e["solver"] in labels for k in ("p50", "p95")])
        integer_axis(ax.xaxis, sizes)
        ax.set_xlabel("tasks n")
        ax.set_ylabel("wall time per solve (s)")
        ax.set_title("Latency (p50, whisker to p95)" + (f": {title}" if title else ""), fontsize=10)
        ax.grid(alpha=0.3, which="both")
        legend_outside(ax)
    return fig


def _time_scale(ax, values: Sequence[float], axis: str = "y") -> bool:
    """Log scale for times spanning a decade or more; plain numbers either way. True if log."""
    log = bool(values) and max(values) / max(min(values), 1e-9) >= 10
    a = ax.yaxis if axis == "y" else ax.xaxis
    if log:
        (ax.set_yscale if axis == "y" else ax.set_xscale)("log")
        a.set_minor_formatter(matplotlib.ticker.NullFormatter())
    a.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    return log


def latency_plot(table, order, colours) -> bytes:
    styles = {s: {"color": colours[s], "marker": "o", "linestyle": "-"} for s in order}
    return _png(latency_figure(table, styles, facets(order)))


def anytime_figure(
    rows: Sequence[Mapping[str, Any]],
    styles: dict[str, dict[str, Any]],
    groups: Sequence[tuple[str, list[str]]],
    instance_name: str,
    reference: float | None,
):
    """Best objective so far vs time for each solver on one instance (lowest seed)."""
    fig, axes = _grid(len(groups))
    for ax, (title, labels) in zip(axes, groups):
        times: list[float] = []
        for s in labels:
            rs = sorted(
                (r for r in rows if label_of(r) == s and r["status"] == "ok" and r["feasible"]), key=lambda r: r["seed"]
            )
            if not rs:
                continue
            r = rs[0]
            pts = [(t, v) for t, v in (r["trace"] or [])]
            end = max(r["runtime"] or 0.0, pts[-1][0] if pts else 0.0, 1e-3)
            if not pts:
                pts = [(end, r["objective"])]
            ts = [max(t, 1e-3) for t, _ in pts] + [end]
            vs = [v for _, v in pts] + [pts[-1][1]]
            st = styles[s]
            ax.step(ts, vs, where="post", color=st["color"], linestyle=st["linestyle"], label=s, lw=1.6)
            ax.plot(ts[0], vs[0], st["marker"], color=st["color"], ms=4)
            times += ts
        if reference is not None:
            ax.axhline(reference, color="black", ls="--", lw=1, label="reference")
            lo, hi = ax.get_ylim()
            pad = 0.03 * max(abs(hi - lo), abs(reference), 1e-9)
            ax.set_ylim(min(lo, reference - pad), max(hi, reference + pad))  # the reference in view
        log = _time_scale(ax, times, axis="x")
        ax.set_xlabel("time since solve start (s" + (", log scale)" if log else ")"))
        ax.set_ylabel("best objective so far (eq. 4)")
        ax.set_title(plain(f"Anytime curves on {instance_name}" + (f": {title}" if title else "")), fontsize=10)
        ax.grid(alpha=0.3, which="both")
        legend_outside(ax)
    return fig


def anytime_plot(rows, order, colours, instance_name, reference) -> bytes:
    styles = {s: {"color": colours[s], "marker": "o", "linestyle": "-"} for s in order}
    return _png(anytime_figure(rows, styles, facets(order), instance_name, reference))


def quality_latency_figure(
    points: Sequence[Mapping[str, Any]],
    styles: dict[str, dict[str, Any]],
    base_of: dict[str, str],
    front: Sequence[int],
    *,
    title: str,
    xlabel: str = "median decision time (s, log scale)",
    ylabel: str = "median gap to reference (%)",
):
    """One point per solver variant (median gap against median decision time), a whisker up to
    its p95 gap (the tail), the variants of a solver joined by a thin line, and the Pareto front
    (no other point is both faster and better) drawn as a black step line; front points, or all
    when few, carry their label. A point with ``ttt1`` (an anytime solver: its median time to
    within 1 % of the reference) gets a hollow marker there at 1 %, dotted to its point."""
    fig, ax = plt.subplots(figsize=(10, 5.8), layout="constrained")
    xs = [max(p["median_time"], 1e-5) for p in points]
    ys = [100 * p["median_gap"] for p in points]
    for i, p in enumerate(points):
        colour = styles[p["solver"]]["color"]
        if p.get("p95_gap") is not None and 100 * p["p95_gap"] > ys[i]:
            ax.plot([xs[i], xs[i]], [ys[i], 100 * p["p95_gap"]], "-", color=colour, lw=1.0, alpha=0.7, zorder=2)
            ax.plot(xs[i], 100 * p["p95_gap"], "_", color=colour, ms=9, mew=1.5, zorder=2)
        if p.get("ttt1") is not None:
            tx = max(p["ttt1"], 1e-5)
            ax.plot([tx, xs[i]], [min(1.0, ys[i]), ys[i]], ":", color=colour, lw=1.0, zorder=2)
            ax.plot(
                tx,
                min(1.0, ys[i]),
                styles[p["solver"]]["marker"],
                ms=7,
                markerfacecolor="white",
                markeredgecolor=colour,
                markeredgewidth=1.4,
                zorder=3,
            )
    if any(p.get("p95_gap") is not None for p in points):
        ax.plot([], [], "-", color="grey", lw=1.0, label="whisker: p95 gap")
    if any(p.get("ttt1") is not None for p in points):
        ax.plot([], [], "o", ms=7, markerfacecolor="white", markeredgecolor="grey", label="hollow: time to 1 %")
    bases: dict[str, list[int]] = {}
    for i, p in enumerate(points):
        bases.setdefault(base_of.get(p["solver"], p["solver"]), []).append(i)
    for base, idx in sorted(bases.items()):
        idx = sorted(idx, key=lambda i: xs[i])
        colour = styles[points[idx[0]]["solver"]]["color"]
        if len(idx) > 1:
            ax.plot([xs[i] for i in idx], [ys[i] for i in idx], "-", color=colour, lw=0.8, alpha=0.5)
        for i in idx:
            ax.plot(
                xs[i],
                ys[i],
                styles[points[i]["solver"]]["marker"],
                color=colour,
                ms=7,
                markeredgecolor="black",
                markeredgewidth=0.4,
            )
        # the legend names the solver by its colour; the marker tells its variants apart
        ax.plot([], [], "o", color=colour, ms=7, markeredgecolor="black", markeredgewidth=0.4, label=base)
    if front:
        fx = [xs[i] for i in front]
        fy = [ys[i] for i in front]
        ax.step(fx, fy, where="post", color="black", ls="--", lw=1.2, label="Pareto front", zorder=1)
        ax.plot(fx, fy, "o", ms=12, markerfacecolor="none", markeredgecolor="black", zorder=1)
    ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(plain(title), fontsize=11)
    ax.grid(alpha=0.3, which="both")
    legend_outside(ax)
    # front points first, so they get the best spots; the rest while there is room
    order = list(front) + [i for i in range(len(points)) if i not in set(front)]
    _place_labels(
        ax,
        [(xs[i], ys[i], points[i]["solver"], i in set(front)) for i in order],
        limit=len(front) if len(points) > 30 else None,
    )
    return fig


def _place_labels(
    ax, items: Sequence[tuple[float, float, str, bool]], limit: int | None = None, fontsize: float = 7.5
) -> None:
    """Label points without overlapping each other or the markers: each label takes the free
    spot nearest its point among a ring of offsets; with none free, the first ``limit`` labels
    (all when None) take the spot overlapping least and the others are left out."""
    fig = ax.figure
    fig.canvas.draw()  # final limits and layout, so data -> pixel is right
    px = fig.dpi / 72.0
    h = fontsize * px * 1.25
    frame = ax.get_window_extent()
    taken: list[tuple[float, float, float, float]] = []
    for x, y, _, _ in items:
        X, Y = ax.transData.transform((x, y))
        taken.append((X - 6, Y - 6, X + 6, Y + 6))
    offsets = [(dx, dy) for dy in (3, -11, 12, -20, 22, -30, 32, -40) for dx in (7, -7)] + [(0, 16), (0, -24)]

    def overlap(box) -> float:
        return sum(
            max(0.0, min(box[2], b[2]) - max(box[0], b[0])) * max(0.0, min(box[3], b[3]) - max(box[1], b[1]))
            for b in taken
        )

    for k, (x, y, text, on_front) in enumerate(items):
        X, Y = ax.transData.transform((x, y))
        w = len(text) * fontsize * px * 0.56
        best = None
        for dx, dy in offsets:
            x0 = X + dx if dx >= 0 else X + dx - w
            box = (x0, Y + dy, x0 + w, Y + dy + h)
            if not (frame.x0 <= box[0] and box[2] <= frame.x1 and frame.y0 <= box[1] and box[3] <= frame.y1):
                continue
            cost = overlap(box)
            if best is None or cost < best[0]:
                best = (cost, dx, dy, box)
            if cost == 0:
                break
        if best is None or (best[0] > 0 and limit is not None and k >= limit):
            continue
        _, dx, dy, box = best
        taken.append(box)
        ax.annotate(
            text,
            (x, y),
            textcoords="offset pixels",
            xytext=(dx, dy),
            fontsize=fontsize,
            ha="left" if dx >= 0 else "right",
            va="bottom",
            color="black" if on_front else "#555555",
            fontweight="bold" if on_front else "normal",
        )


def routes_plot(inst: Instance, runs: Sequence[Mapping[str, Any]], order: Sequence[str]) -> bytes:
    """PNG of :func:`routes_figure`."""
    return _png(routes_figure(inst, runs, order))


def routes_figure(
    inst: Instance, runs: Sequence[Mapping[str, Any]], order: Sequence[str], *, value: str = "gap", what: str = "gap"
):
    """One map per distinct plan on ``inst`` (robots squares, tasks dots sized by reward),
    titled with the solvers that found it: solvers with the same plan share one map."""
    import json

    maps: dict[str, tuple[list[str], Mapping[str, Any]]] = {}
    for s in order:
        mine = sorted((x for x in runs if label_of(x) == s and x["routes"] is not None), key=lambda x: x["seed"])
        if mine:
            key = json.dumps(mine[0]["routes"], sort_keys=True)
            maps.setdefault(key, ([], mine[0]))[0].append(s)
    shown = [(", ".join(labels) + (" (same plan)" if len(labels) > 1 else ""), run) for labels, run in maps.values()]
    cols = min(3, max(1, len(shown)))
    rows_n = max(1, -(-len(shown) // cols))
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.2 * cols, 4.0 * rows_n), squeeze=False, layout="constrained")
    for ax, (s, run) in zip(axes.flat, shown):
        draw_plan(ax, inst, run["routes"])
        gap_txt = f", {what} {100 * run[value]:.2f}%" if run.get(value) is not None else ""
        ax.set_title(plain(f"{s}: {run['objective']:.4g}{gap_txt}"), fontsize=9, wrap=True)
        style_map_axes(ax)
    for ax in list(axes.flat)[len(shown) :]:
        ax.axis("off")
    fig.suptitle(plain(f"Plans on {inst.name} (n={inst.n}, m={inst.m}); squares = robots, dot size = reward"))
    return fig


def timeline_plot(episodes: Sequence[tuple[str, Sequence[Mapping[str, Any]]]], instance_name: str) -> bytes:
    """PNG of :func:`timeline_figure`."""
    return _png(timeline_figure(episodes, instance_name))


def timeline_figure(episodes: Sequence[tuple[str, Sequence[Mapping[str, Any]]]], instance_name: str):
    """Robots' activity over one episode per policy: a bar from deployment to retirement
    (or the episode's end), a dot per completed task, a cross where a robot ran out of
    resources. ``episodes``: (policy, event log) pairs (mrta_opt.dynamic.record events)."""
    fig, axes = plt.subplots(len(episodes), 1, figsize=(10, 1.2 + 2.2 * len(episodes)), squeeze=False, sharex=True)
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
    fig.suptitle(
        plain(f"Robot activity on {instance_name} (bar: deployed; dot: task completed; x: exhausted)"), fontsize=10
    )
    fig.tight_layout()
    return fig
