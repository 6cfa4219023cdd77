"""``mrta evaluate``: feasibility and eq. 4 breakdown of a solution (exit 1 if infeasible)."""

from mrta_opt.evaluator import evaluate
from mrta_opt.instance import Instance
from mrta_opt.io import dumps
from mrta_opt.solution import Solution


def register(sub) -> None:
    p = sub.add_parser("evaluate", help="check a solution against an instance")
    p.add_argument("instance")
    p.add_argument("solution")
    p.add_argument("--json", action="store_true", help="print the full breakdown as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    inst = Instance.load(args.instance)
    sol = Solution.load(args.solution)
    ev = evaluate(inst, sol.routes)
    if args.json:
        print(dumps(ev.to_dict()), end="")
    else:
        print(f"objective {ev.objective:.6f}  reward {ev.reward:.6f}  activation {ev.activation_cost:.6f}  "
              f"distance_cost {ev.distance_cost:.6f}  tasks {ev.tasks_served}/{inst.n}  robots {ev.robots_used}/{inst.m}")
        for r in ev.per_robot:
            print(f"  {r.robot}: {len(r.tasks)} tasks, value {r.value:.6f}, distance {r.distance:.6f}")
        if abs(ev.objective - sol.objective) > 1e-6 * max(1.0, abs(ev.objective)):
            print(f"  note: the file claims objective {sol.objective:.6f}")
        print("feasible" if ev.feasible else f"INFEASIBLE ({len(ev.violations)} violations)")
        for v in ev.violations:
            print(f"  - {v.message}")
    return 0 if ev.feasible else 1
