"""Solve one instance with two solvers and compare them (the toolkit's five-line path, spelt out).

    python examples/solve_one.py                      # a generated 20-task instance
    python examples/solve_one.py --instance instances/paper-static/paper-static-n40-m8-k3-s0.json
    python examples/solve_one.py --tiny --out /tmp/ex # tiny budget (the test runs this)

Writes the instance and each solver's mrta-solution/1 under --out (a temporary folder by default).
"""

import argparse
import os
import tempfile
from pathlib import Path

from mrta_opt import Instance, evaluate, solve
from mrta_opt.generate import generate

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--instance", help="an mrta-instance/1 file (default: generate one)")
parser.add_argument("--out", help="folder for the solutions (default: a new temporary folder)")
parser.add_argument(
    "--tiny",
    action="store_true",
    default=bool(os.environ.get("MRTA_EXAMPLES_TINY")),
    help="tiny budget (also: MRTA_EXAMPLES_TINY=1)",
)
args = parser.parse_args()
out = Path(args.out or tempfile.mkdtemp(prefix="mrta-solve-one-"))
out.mkdir(parents=True, exist_ok=True)

# 1. An instance: load a file, or generate one (same family, sizes and seed -> same instance).
if args.instance:
    inst = Instance.load(args.instance)
else:
    inst = generate("uniform", n=8 if args.tiny else 20, m=3 if args.tiny else 5, k=3, seed=0)
inst.dump(out / "instance.json")
print(f"instance {inst.name}: {inst.n} tasks, {inst.m} robots, K = {inst.k} resources")

# 2. Two solvers: a fast constructive one and OR-Tools' routing search. Budgets: a time limit,
#    plus OR-Tools' solution_limit so the tiny run is reproducible on a loaded machine.
time_limit = 1.0 if args.tiny else 5.0
runs = {
    "greedy": {},
    "ortools": {"solution_limit": 50} if args.tiny else {},
}
solutions = {}
for name, params in runs.items():
    sol, raw = solve(name, inst, time_limit=time_limit, seed=0, params=params)
    solutions[name] = sol
    sol.dump(out / f"{name}.json")

# 3. Evaluate: every score comes from the one evaluator (the solver's own claim is not used).
print(f"{'solver':10} {'objective':>10} {'reward':>9} {'distance':>9} {'tasks':>6} {'robots':>6} feasible")
for name, sol in solutions.items():
    ev = evaluate(inst, sol.routes)
    print(
        f"{name:10} {ev.objective:10.3f} {ev.reward:9.3f} {ev.distance_cost:9.3f} "
        f"{ev.tasks_served:>3}/{inst.n:<2} {ev.robots_used:>3}/{inst.m:<2} {ev.feasible}"
    )

best = max(solutions, key=lambda s: solutions[s].objective)
print(f"best: {best}; files in {out} (draw it: mrta plot {out / 'instance.json'} {out / (best + '.json')} -o plan.png)")
