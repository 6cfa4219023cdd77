"""The report's answer-first parts: ties, the Pareto figure's tail and time to 1 %, visible 0 %
bars, route maps where plans differ, code versions in Conditions, escaped names."""

import dataclasses
import json

import matplotlib.collections
import matplotlib.colors

from bench_helpers import EmptySolver, GreedyTestSolver
from mrta_opt.bench import plots
from mrta_opt.bench.conditions import code_versions
from mrta_opt.bench.executors import InlineExecutor
from mrta_opt.bench.gaps import solver_order, solver_ranks
from mrta_opt.bench.jobs import InstanceRef, make_jobs
from mrta_opt.bench.record import RunRecord
from mrta_opt.bench.report import routes_instance, write_report
from mrta_opt.bench.runner import run_jobs
from mrta_opt.bench.sections import SetData, quality_points
from mrta_opt.bench.store import Store


def _run(
    solver, sha, gap, runtime, *, n=5, routes=None, objective=1.0, seed=0, time_limit=1.0, trace=None, ref_value=None
):
    return RunRecord(
        solver=solver,
        label=solver,
        instance_sha256=sha,
        instance_name=sha,
        n=n,
        seed=seed,
        time_limit=time_limit,
        status="ok",
        feasible=True,
        gap=gap,
        runtime=runtime,
        routes=routes or {"A0": []},
        objective=objective,
        trace=trace or [],
        ref_value=ref_value,
    )


def _set(rows):
    return SetData(
        name="t",
        slug="t",
        rows=rows,
        episodes=[],
        order=solver_order(rows),
        gaps=[],
        latency=[],
        distance_gaps=[],
        time_limit_of={r.label: r.time_limit for r in rows},
        base_of={r.label: r.solver for r in rows},
    )


def test_ties_share_a_rank_and_the_faster_comes_first():
    # before: ties broke by name, so "ga" ranked above "greedy" at the same 0 % and 800x the time
    rows = [
        _run("ga", "x", 0.0, 8.0),
        _run("greedy", "x", 0.0, 0.01),
        _run("ga", "y", 0.0, 8.0),
        _run("greedy", "y", 0.0, 0.01),
        _run("auction", "x", 0.1, 0.001),
        _run("auction", "y", 0.2, 0.001),
    ]
    assert solver_order(rows) == ["greedy", "ga", "auction"]
    assert solver_ranks(rows) == {"greedy": 1, "ga": 1, "auction": 3}


def test_pareto_points_carry_the_tail_and_time_to_one_percent():
    rows = []
    for i, sha in enumerate("abcd"):
        # an anytime solver: uses its whole 1 s limit, but was within 1 % of the reference at 0.2 s
        rows.append(_run("ls", sha, 0.0, 1.0, objective=10.0, ref_value=10.0, trace=[[0.05, 5.0], [0.2, 9.95]]))
        rows.append(_run("fast", sha, 0.1 * i, 0.001, objective=10 - i, ref_value=10.0, trace=[[0.001, 10 - i]]))
    s = _set(rows)
    pts, front, _, _ = quality_points(s, {})
    by = {p["solver"]: p for p in pts}
    assert by["ls"]["ttt1"] == 0.2 and by["ls"]["ttt1_share"] == 1.0 and by["ls"]["median_time"] == 1.0
    assert "ttt1" not in by["fast"]  # it stops by itself: its time is its decision time
    assert abs(by["fast"]["p95_gap"] - 0.285) < 1e-9 and abs(by["fast"]["median_gap"] - 0.15) < 1e-9
    styles = plots.solver_styles(["ls", "fast"], {})
    fig = plots.quality_latency_figure(pts, styles, {}, front, title="t")
    ax = fig.axes[0]
    hollow = [ln for ln in ax.lines if ln.get_markerfacecolor() == "white" and len(ln.get_xdata()) == 1]
    assert [float(ln.get_xdata()[0]) for ln in hollow] == [0.2]
    tails = [
        ln
        for ln in ax.lines
        if len(ln.get_ydata()) == 2 and [round(float(y), 9) for y in ln.get_ydata()] == [15.0, 28.5]
    ]
    assert len(tails) == 1  # the whisker from the median to the p95 gap
    plots.plt.close(fig)


def test_zero_gap_bars_are_drawn():
    rows = [_run("milp", "x", 0.0, 0.1), _run("greedy", "x", 0.0, 0.001), _run("auction", "x", 0.2, 0.001)]
    order = solver_order(rows)
    styles = plots.solver_styles(order, {})
    fig = plots.gap_figure(rows, order, styles, plots.facets(order))
    bars_ax = fig.axes[1]
    zero_lines = [c for c in bars_ax.collections if isinstance(c, matplotlib.collections.LineCollection)]
    colours = {matplotlib.colors.to_hex(c) for lc in zero_lines for c in lc.get_colors()}
    assert colours == {matplotlib.colors.to_hex(styles[s]["color"]) for s in ("milp", "greedy")}
    assert bars_ax.get_ylim()[0] < 0  # the lines at 0 are not on the axis itself
    plots.plt.close(fig)


def test_route_maps_go_where_plans_differ_and_share_a_map_per_plan(make_instance):
    same = {"A0": ["T1"], "A1": []}
    rows = [_run(s, "big", 0.0, 0.1, n=9, routes=same) for s in ("milp", "cpsat", "greedy")]
    rows += [
        _run("milp", "small", 0.0, 0.1, n=4, routes={"A0": ["T1"], "A1": []}, objective=3.0),
        _run("cpsat", "small", 0.0, 0.1, n=4, routes={"A0": ["T1"], "A1": []}, objective=3.0),
        _run("greedy", "small", 0.2, 0.1, n=4, routes={"A0": [], "A1": ["T0"]}, objective=2.0),
    ]
    s = _set(rows)
    assert routes_instance(s) == "small"  # before: the largest, "big", with three identical maps
    inst = make_instance(4, 2, seed=0)
    fig = plots.routes_figure(inst, [r for r in rows if r.instance_sha256 == "small"], s.order)
    titles = [ax.get_title() for ax in fig.axes if ax.axison]
    assert len(titles) == 2 and titles[0].startswith("cpsat, milp (same plan): 3")
    plots.plt.close(fig)


def test_conditions_show_the_code_versions():
    runs = [{"code_commit": "a" * 40, "code_dirty": False, "code_tree": "t"}] * 3
    runs += [
        {"code_commit": "b" * 40, "code_dirty": True, "code_tree": "u"},
        {"code_commit": None, "code_dirty": None, "code_tree": None},
    ]
    assert code_versions(runs) == (
        "aaaaaaaaaa (3 runs); bbbbbbbbbb+changes (1 run); unknown (made before code versions were recorded) (1 run)"
    )


def test_names_from_the_store_are_escaped(tmp_path, make_instance):
    nasty = "<script>alert(1)</script>\n# heading **bold** `x`\x00|end"
    inst = dataclasses.replace(make_instance(4, 2, seed=0), name=nasty)
    ref = InstanceRef.from_instance(inst, set_name="<b>set</b>")
    db = tmp_path / "r.sqlite"
    with Store(db) as st:
        run_jobs(make_jobs([ref], [GreedyTestSolver(), EmptySolver()], [0], 1.0), st, InlineExecutor(), progress=False)
    out = write_report(db, tmp_path / "rep", bounds=False)
    md = (out / "report.md").read_text()
    page = (out / "index.html").read_text()
    for text in (md, page):
        assert "\x00" not in text and "<script>" not in text and "<b>set" not in text
    assert "\x00" not in (out / "references.tex").read_text()
    assert not any(line.startswith("# heading") for line in md.splitlines())
    assert r"\<script\>alert(1)\</script\>\\x0a\# heading \*\*bold\*\* \`x\`\\x00\|end" in md
    assert "&lt;script&gt;alert(1)&lt;/script&gt;\\x0a# heading **bold** `x`\\x00|end" in page
    assert "<strong>bold" not in page and "<code>x" not in page
    rows = [ln for ln in md.splitlines() if ln.startswith("| ") and "script" in ln]
    assert rows and all(ln.count(" | ") == rows[0].count(" | ") for ln in rows)  # no cell split by "|"
    json.dumps(md)  # plain text throughout


def test_a_report_over_several_code_versions_says_so_up_front(tmp_path, make_instance):
    refs = [InstanceRef.from_instance(make_instance(4, 2, seed=0), set_name="t")]
    db = tmp_path / "r.sqlite"
    with Store(db) as st:
        for solver, commit in ((GreedyTestSolver(), "a"), (EmptySolver(), "b")):
            run_jobs(
                make_jobs(refs, [solver], [0], 1.0),
                st,
                InlineExecutor(),
                progress=False,
                code={"commit": commit * 40, "dirty": False, "tree": commit, "version": "0"},
            )
    md = (write_report(db, tmp_path / "rep", bounds=False) / "report.md").read_text()
    head = md.split("## Summary")[0]
    assert "**The runs were made by 2 versions of the code**" in head
    assert "| code (runs.code\\_commit) | aaaaaaaaaa (1 run); bbbbbbbbbb (1 run) |" in md
