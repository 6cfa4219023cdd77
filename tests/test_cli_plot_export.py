"""``mrta plot`` (map + routes, PNG/PDF) and ``mrta export`` (VRPLIB ``.sol``): outputs, the
one-line errors (exit 2, nothing written) and the CVRPLIB round trip."""

from __future__ import annotations

import json

import pytest
import vrplib

from mrta_opt.cli import main
from mrta_opt.evaluator import evaluate
from mrta_opt.instance import Instance
from mrta_opt.solution import Solution
from mrta_opt.solvers.run import solve
from mrta_opt.vrplib_import import import_vrplib, read_vrplib_solution, solution_plan
from tests.conftest import CVRPLIB, ROOT, random_instance


@pytest.fixture
def planned(tmp_path):
    inst = random_instance(9, 3, seed=4)
    ipath, spath = tmp_path / "inst.json", tmp_path / "sol.json"
    inst.dump(ipath)
    solve("greedy", inst, time_limit=1.0)[0].dump(spath)
    return inst, ipath, spath


def _one_error_line(err: str, *needles: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mrta: error: "), err
    for n in needles:
        assert n in lines[0], (n, err)


# ------------------------------------------------------------------------------- plot
@pytest.mark.parametrize("suffix,magic", [(".png", b"\x89PNG"), (".pdf", b"%PDF")])
def test_plot_writes_the_format_of_the_suffix(planned, tmp_path, suffix, magic, capfd):
    _, ipath, spath = planned
    out = tmp_path / f"plan{suffix}"
    assert main(["plot", str(ipath), str(spath), "-o", str(out)]) == 0
    assert out.read_bytes().startswith(magic)
    assert capfd.readouterr().out == ""  # the note goes to stderr


def test_plot_map_alone(planned, tmp_path):
    _, ipath, _ = planned
    out = tmp_path / "map.png"
    assert main(["plot", str(ipath), "-o", str(out)]) == 0
    assert out.read_bytes().startswith(b"\x89PNG")


def test_plot_draws_the_routes(planned):
    """The figure has one route line per used robot, in that robot's colour."""
    import matplotlib.pyplot as plt

    from mrta_opt.plotting import draw_plan, robot_colour

    inst, _, spath = planned
    sol = Solution.load(spath)
    fig, ax = plt.subplots()
    draw_plan(ax, inst, sol.routes)
    used = [i for i, r in enumerate(inst.robot_ids) if sol.routes.get(r)]
    assert used
    assert [tuple(line.get_color()) for line in ax.get_lines()] == [tuple(robot_colour(i)) for i in used]
    plt.close(fig)


@pytest.mark.parametrize("case", ["suffix", "unknown_robot", "unknown_task", "bad_json", "missing_solution"])
def test_plot_bad_input_one_line_exit_2_nothing_written(planned, tmp_path, capfd, case):
    inst, ipath, spath = planned
    out = tmp_path / "plan.png"
    out.write_bytes(b"old")  # an existing output survives a refused run untouched
    args = ["plot", str(ipath), str(spath), "-o", str(out)]
    needle = ""
    if case == "suffix":
        args[-1], needle = str(tmp_path / "plan.jpg"), "--out"
    elif case in ("unknown_robot", "unknown_task"):
        d = json.loads(spath.read_text())
        if case == "unknown_robot":
            d["routes"]["ZZ"], needle = [], "unknown robot id"
        else:
            d["routes"][inst.robot_ids[0]] = ["T404"]
            needle = "unknown task id 'T404'"
        spath.write_text(json.dumps(d))
    elif case == "bad_json":
        ipath.write_text("{not json")
        needle = str(ipath)
    else:
        spath.unlink()
        needle = str(spath)
    capfd.readouterr()
    assert main(args) == 2
    _one_error_line(capfd.readouterr().err, needle)
    assert out.read_bytes() == b"old"
    assert not (tmp_path / "plan.jpg").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


# ----------------------------------------------------------------------------- export
@pytest.mark.parametrize("name", ["P-n16-k8", "E-n22-k4", "A-n32-k5"])
def test_export_round_trips_a_published_cvrplib_optimum(tmp_path, name, capfd):
    """The published .sol, as a plan, exported and read back: the same routes and cost."""
    sol_file = CVRPLIB / f"{name}.sol"
    inst = import_vrplib(CVRPLIB / f"{name}.vrp")
    routes, cost = read_vrplib_solution(sol_file)
    plan = solution_plan(inst, routes)
    ev = evaluate(inst, plan)
    assert ev.feasible and ev.distance_cost == cost
    ipath, spath, out = tmp_path / "inst.json", tmp_path / "sol.json", tmp_path / f"{name}.sol"
    inst.dump(ipath)
    Solution.from_evaluation(instance=inst.name, solver="published", routes=plan, evaluation=ev, runtime_s=0.0).dump(
        spath
    )
    assert main(["export", "--sol", str(spath), str(ipath), "-o", str(out)]) == 0
    assert read_vrplib_solution(out) == (routes, cost)
    assert vrplib.read_solution(out) == vrplib.read_solution(sol_file)  # what any VRPLIB reader sees
    assert "# Cost: the evaluator's distance cost" in out.read_text()


def test_export_committed_instance_json(tmp_path):
    """The committed instances/cvrplib/*.json number their tasks as CVRPLIB does."""
    inst = Instance.load(ROOT / "instances" / "cvrplib" / "P-n16-k8.json")
    routes, cost = read_vrplib_solution(CVRPLIB / "P-n16-k8.sol")
    plan = solution_plan(inst, routes)
    spath, out = tmp_path / "sol.json", tmp_path / "out.sol"
    Solution.from_evaluation(
        instance=inst.name, solver="published", routes=plan, evaluation=evaluate(inst, plan), runtime_s=0.0
    ).dump(spath)
    assert (
        main(["export", "--sol", str(spath), str(ROOT / "instances" / "cvrplib" / "P-n16-k8.json"), "-o", str(out)])
        == 0
    )
    assert read_vrplib_solution(out) == (routes, cost)


def test_export_multi_robot_numbering_and_objective_cost(planned, capfd):
    inst, ipath, spath = planned
    capfd.readouterr()
    assert main(["export", "--sol", str(spath), str(ipath), "-o", "-"]) == 0
    text = capfd.readouterr().out
    sol = Solution.load(spath)
    used = [r for r in inst.robot_ids if sol.routes.get(r)]
    lines = [ln for ln in text.splitlines() if ln.startswith("Route #")]
    assert len(lines) == len(used)
    for line, rid in zip(lines, used):
        assert [int(c) for c in line.split(":")[1].split()] == [inst.task_index(t) + 1 for t in sol.routes[rid]]
    assert f"Cost: {sol.objective}" in text or f"Cost: {round(sol.objective)}" in text
    assert "# Cost: the plan's objective" in text
    assert "# robots: " + ", ".join(f"route {i + 1} = {r}" for i, r in enumerate(used)) in text


@pytest.mark.parametrize("case", ["infeasible", "other_instance", "missing"])
def test_export_bad_input_one_line_exit_2(planned, tmp_path, capfd, case):
    inst, ipath, spath = planned
    out = tmp_path / "out.sol"
    needle = ""
    if case == "infeasible":
        d = json.loads(spath.read_text())
        d["routes"] = {inst.robot_ids[0]: list(inst.task_ids), **{r: [] for r in inst.robot_ids[1:]}}
        spath.write_text(json.dumps(d))
        needle = "only a feasible plan exports"
    elif case == "other_instance":
        d = json.loads(spath.read_text())
        d["instance"] = "another"
        spath.write_text(json.dumps(d))
        needle = "is a solution of instance 'another'"
    else:
        spath.unlink()
        needle = str(spath)
    capfd.readouterr()
    assert main(["export", "--sol", str(spath), str(ipath), "-o", str(out)]) == 2
    _one_error_line(capfd.readouterr().err, needle)
    assert not out.exists()
