import matplotlib.pyplot as plt
import pytest

from mrta_opt.bench import plots
from mrta_opt.bench.latency import pareto_front


def test_facets_keep_at_most_max_series_per_axes():
    order = [f"s{i}" for i in range(23)]
    groups = plots.facets(order)
    assert [len(g) for _, g in groups] == [8, 8, 7]  # balanced, rank order kept
    assert [t for t, _ in groups] == ["ranks 1-8", "ranks 9-16", "ranks 17-23"]
    assert [s for _, g in groups for s in g] == order
    assert plots.facets(order[:10]) == [("", order[:10])]
    tl = {s: (1.0 if i % 2 else 5.0) for i, s in enumerate(order)}
    by_tl = plots.facets(order, tl)
    assert [t for t, _ in by_tl] == [
        "time limit 1 s, part 1 of 2",
        "time limit 1 s, part 2 of 2",
        "time limit 5 s, part 1 of 2",
        "time limit 5 s, part 2 of 2",
    ]
    assert [t for t, _ in plots.facets(order[:14], tl)] == ["time limit 1 s", "time limit 5 s"]
    assert all(len(g) <= plots.MAX_SERIES for _, g in by_tl)
    assert all(tl[s] == 1.0 for s in by_tl[0][1])


def test_styles_colour_by_solver_and_mark_its_variants():
    base = {"ga (1 s)": "ga", "ga (5 s)": "ga", "pso": "pso"}
    st = plots.solver_styles(list(base), base)
    assert st["ga (1 s)"]["color"] == st["ga (5 s)"]["color"] != st["pso"]["color"]
    assert st["ga (1 s)"]["marker"] != st["ga (5 s)"]["marker"]


def _latency(n_solvers):
    return [
        {"solver": f"s{i}", "n": n, "p50": 0.01 * (i + 1) * n, "p95": 0.02 * (i + 1) * n}
        for i in range(n_solvers)
        for n in (5, 10, 20)
    ]


def test_latency_figure_facets_legends_outside_and_integer_ticks():
    order = [f"s{i}" for i in range(14)]
    styles = plots.solver_styles(order, {})
    fig = plots.latency_figure(_latency(14), styles, plots.facets(order))
    fig.canvas.draw()
    axes = [ax for ax in fig.axes if ax.get_legend() is not None]
    assert len(axes) == 2
    for ax in axes:
        legend = ax.get_legend()
        assert len(legend.get_texts()) <= plots.MAX_SERIES
        # the legend sits right of the axes, not over the data
        assert legend.get_window_extent().x0 >= ax.get_window_extent().x1
        assert [t.get_text() for t in ax.get_xticklabels()] == ["5", "10", "20"]
    enc = plots.encode(fig)
    assert enc["png"][:8] == b"\x89PNG\r\n\x1a\n" and enc["pdf"][:5] == b"%PDF-"


def test_many_task_counts_get_integer_ticks_only():
    fig, ax = plt.subplots()
    ax.plot([15, 16, 17, 18, 19, 20, 21, 22, 31, 49, 50, 79], range(12))
    plots.integer_axis(ax.xaxis, [15, 16, 17, 18, 19, 20, 21, 22, 31, 49, 50, 79])
    fig.canvas.draw()
    ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks)
    plt.close(fig)


def test_pareto_front_keeps_only_undominated_points():
    pts = [(1, 5), (2, 3), (2, 4), (3, 3), (0.5, 9), (4, 0), (4, 0)]
    assert pareto_front(pts) == [4, 0, 1, 5]
    assert pareto_front([]) == []


def test_pareto_front_counts_the_tail():
    # greedy: optimal at the median, far off at the p95; milp: never off but slower. On (time,
    # median) alone greedy dominates milp; with the tail both are on the front.
    greedy, milp, slow_bad = (0.001, 0.0, 0.22), (0.03, 0.0, 0.0), (0.5, 0.0, 0.3)
    assert pareto_front([g[:2] for g in (greedy, milp, slow_bad)]) == [0]
    assert pareto_front([greedy, milp, slow_bad]) == [0, 1]


def test_quality_latency_figure_draws_the_front_and_labels_points():
    points = [
        {"solver": s, "median_time": t, "median_gap": g, "runs": 3}
        for s, t, g in (("fast", 0.001, 0.3), ("slow", 10.0, 0.0), ("bad", 5.0, 0.5), ("ga (1 s)", 1.0, 0.1))
    ]
    base = {"fast": "fast", "slow": "slow", "bad": "bad", "ga (1 s)": "ga"}
    front = pareto_front([(p["median_time"], p["median_gap"]) for p in points])
    assert [points[i]["solver"] for i in front] == ["fast", "ga (1 s)", "slow"]
    fig = plots.quality_latency_figure(points, plots.solver_styles(list(base), base), base, front, title="q")
    ax = fig.axes[0]
    assert ax.get_xscale() == "log"
    assert {t.get_text() for t in ax.texts} == {"fast", "slow", "bad", "ga (1 s)"}
    assert "Pareto front" in [t.get_text() for t in ax.get_legend().get_texts()]
    plt.close(fig)


@pytest.mark.parametrize("ratio", [3, 1000])
def test_time_axis_is_log_only_across_decades(ratio):
    fig, ax = plt.subplots()
    plots._time_scale(ax, [1.0, float(ratio)])
    assert ax.get_yscale() == ("log" if ratio >= 10 else "linear")
    plt.close(fig)
