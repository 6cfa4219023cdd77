"""VRPLIB import: every committed CVRPLIB instance, scored on its published routes by the
evaluator, gives exactly the published cost (checks nint rounding and the import)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate
from mrta_opt.instance import Instance
from mrta_opt.io import dumps
from mrta_opt.vrplib_import import import_vrplib, read_vrplib_solution, reward_bound, solution_plan
from tests.conftest import CVRPLIB

ROOT = Path(__file__).resolve().parents[1]
NAMES = sorted(p.stem for p in CVRPLIB.glob("*.vrp"))
#: instances/cvrplib/vrplib/README.md: name -> (customers, vehicles, optimal cost).
PUBLISHED = {
    "P-n16-k8": (15, 8, 450),
    "P-n19-k2": (18, 2, 212),
    "P-n20-k2": (19, 2, 216),
    "P-n21-k2": (20, 2, 211),
    "P-n22-k2": (21, 2, 216),
    "P-n22-k8": (21, 8, 603),
    "E-n22-k4": (21, 4, 375),
    "E-n23-k3": (22, 3, 569),
    "A-n32-k5": (31, 5, 784),
    "P-n50-k7": (49, 7, 554),
    "E-n51-k5": (50, 5, 521),
    "A-n80-k10": (79, 10, 1763),
}


def test_all_twelve_instances_present():
    assert NAMES == sorted(PUBLISHED)


@pytest.mark.parametrize("name", NAMES)
def test_published_routes_score_the_published_cost(name):
    inst = import_vrplib(CVRPLIB / f"{name}.vrp")
    n, k, cost = PUBLISHED[name]
    assert (inst.name, inst.n, inst.m, inst.k) == (name, n, k, 1)
    assert inst.return_to_start and inst.distance_rounding == "nint" and not inst.activation_cost.any()
    assert inst.resources == ("load",) and len(set(inst.capacity[:, 0])) == 1
    routes, sol_cost = read_vrplib_solution(CVRPLIB / f"{name}.sol")
    assert sol_cost == cost
    ev = evaluate(inst, solution_plan(inst, routes))
    assert ev.feasible and ev.tasks_served == n
    assert ev.distance == cost  # exact: nint legs are integers
    assert ev.objective == n * inst.reward[0] - cost


@pytest.mark.parametrize("name", NAMES)
def test_reward_forces_full_service(name):
    inst = import_vrplib(CVRPLIB / f"{name}.vrp")
    r = inst.reward[0]
    assert np.all(inst.reward == r)
    # R exceeds the length of any plan: a plan leaving a task out is worth at most (n-1)R,
    # less than the published optimum's nR - cost.
    nodes = np.vstack([inst.robot_pos[:1], inst.task_pos])
    d = np.floor(np.sqrt(((nodes[:, None] - nodes[None]) ** 2).sum(-1)) + 0.5)
    assert r == reward_bound(d, 0, inst.m) + 1
    assert r > PUBLISHED[name][2]
    assert (inst.n - 1) * r < inst.n * r - PUBLISHED[name][2]


def test_committed_set_and_best_known():
    d = ROOT / "instances" / "cvrplib"
    best = json.loads((d / "best_known.json").read_text())
    assert sorted(best) == NAMES
    for name in NAMES:
        committed = (d / f"{name}.json").read_text()
        assert committed == dumps(import_vrplib(CVRPLIB / f"{name}.vrp").to_dict())
        inst = Instance.load(d / f"{name}.json")
        _, _, cost = PUBLISHED[name]
        assert best[name] == {
            "objective": inst.n * inst.reward[0] - cost,
            "source": "CVRPLIB published optimum",
            "distance": cost,
        }


VRP = """NAME : neg-n3-k2
COMMENT : (hand made)
TYPE : CVRP
DIMENSION : 4
EDGE_WEIGHT_TYPE : EUC_2D
CAPACITY : 10
NODE_COORD_SECTION
1 -3 0
2 0 4
3 -3 -2
4 1 0
DEMAND_SECTION
1 0
2 5
3 5
4 4
DEPOT_SECTION
1
-1
EOF
"""


def test_negative_coordinates_are_shifted(tmp_path):
    path = tmp_path / "neg-n3-k2.vrp"
    path.write_text(VRP)
    inst = import_vrplib(path)
    assert inst.robot_pos.tolist() == [[0.0, 2.0], [0.0, 2.0]]
    assert inst.task_pos.tolist() == [[3.0, 6.0], [0.0, 0.0], [4.0, 2.0]]
    assert (inst.width, inst.height) == (4.0, 6.0)
    # Legs (unchanged by the shift): depot (-3,0) -> (0,4) = 5, (0,4) -> (1,0) = nint(4.12) = 4,
    # (1,0) -> depot = 4; depot -> (-3,-2) = 2 and back = 2.
    ev = evaluate(inst, {"A0": ["T0", "T2"], "A1": ["T1"]})
    assert ev.feasible and ev.distance == 5 + 4 + 4 + 2 + 2


def test_vehicles_from_comment(tmp_path):
    path = tmp_path / "noname.vrp"
    path.write_text(
        VRP.replace("NAME : neg-n3-k2", "NAME : noname").replace("(hand made)", "(hand made, No of trucks: 3)")
    )
    assert import_vrplib(path).m == 3
    path.write_text(VRP.replace("NAME : neg-n3-k2", "NAME : noname"))
    with pytest.raises(InputError, match="number of vehicles"):
        import_vrplib(path)


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        import_vrplib(tmp_path / "missing.vrp")
    junk = tmp_path / "junk.vrp"
    junk.write_text("hello\n")
    with pytest.raises(InputError):
        import_vrplib(junk)
    geo = tmp_path / "geo-n3-k2.vrp"
    geo.write_text(VRP.replace("EUC_2D", "GEO"))
    with pytest.raises(InputError, match="EUC_2D"):
        import_vrplib(geo)
    with pytest.raises(InputError, match="Route"):
        read_vrplib_solution(junk)


def test_solution_plan_checks_sizes():
    inst = import_vrplib(CVRPLIB / "P-n19-k2.vrp")
    with pytest.raises(InputError, match="3 routes but only 2 robots"):
        solution_plan(inst, [[0], [1], [2]])
    with pytest.raises(InputError, match="customer 19"):
        solution_plan(inst, [[18]])


def test_cli_import_to_stdout_and_file(tmp_path):
    src = CVRPLIB / "P-n16-k8.vrp"
    out = subprocess.run(
        [sys.executable, "-m", "mrta_opt", "import-vrplib", str(src)], capture_output=True, text=True, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout == dumps(import_vrplib(src).to_dict())
    target = tmp_path / "p.json"
    done = subprocess.run(
        [sys.executable, "-m", "mrta_opt", "import-vrplib", str(src), "-o", str(target)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert done.returncode == 0 and target.read_text() == out.stdout


def test_truncated_node_sections_are_refused_naming_dimension(tmp_path):
    # a file cut short (or edited) used to import silently as a smaller instance
    src = (CVRPLIB / "E-n22-k4.vrp").read_text().splitlines()
    cut_coords = [ln for ln in src if not ln.startswith(("21 ", "22 ")) or len(ln.split()) != 3]
    path = tmp_path / "E-n22-k4.vrp"
    path.write_text("\n".join(cut_coords) + "\n")
    with pytest.raises(InputError, match=r"^DIMENSION: .*DIMENSION is 22 but NODE_COORD_SECTION has 20 nodes"):
        import_vrplib(path)
    cut_demand = [ln for ln in src if not ln.startswith(("21 ", "22 ")) or len(ln.split()) != 2]
    path.write_text("\n".join(cut_demand) + "\n")
    with pytest.raises(InputError, match=r"^DIMENSION: .*DIMENSION is 22 but DEMAND_SECTION has 20 nodes"):
        import_vrplib(path)
    path.write_text(VRP.replace("DIMENSION : 4\n", ""))
    with pytest.raises(InputError, match=r"^DIMENSION: missing"):
        import_vrplib(path)


def test_huge_coordinate_names_the_node_section_not_the_reward(tmp_path):
    path = tmp_path / "neg-n3-k2.vrp"
    path.write_text(VRP.replace("2 0 4\n", "2 1e300 4\n"))
    with pytest.raises(InputError, match=r"^NODE_COORD_SECTION: node 2: 1e\+300 is beyond the limit"):
        import_vrplib(path)
    path.write_text(VRP.replace("2 0 4\n", "2 4e11 4\n"))  # each within the limit, R beyond it
    with pytest.raises(InputError, match=r"^NODE_COORD_SECTION: .*reward R = .* is beyond the limit"):
        import_vrplib(path)
    out = subprocess.run(
        [sys.executable, "-m", "mrta_opt", "import-vrplib", str(path), "-o", str(tmp_path / "x.json")],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "NODE_COORD_SECTION" in out.stderr
    assert not (tmp_path / "x.json").exists()
