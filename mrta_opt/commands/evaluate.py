"""``mrta evaluate``: feasibility and eq. 4 breakdown of a solution (exit 1 if infeasible)."""

import sys

from mrta_opt.evaluator import evaluate
from mrta_opt.io import dumps
from mrta_opt.solution import Solution


EXAMPLES = """examples:
  mrta evaluate inst.json sol.json
  mrta evaluate inst.json sol.json --json | python3 -m json.tool"""


def register(sub) -> None:
    p = sub.add_parser(
        "evaluate",
        help="check a solution against an instance",
        description="Check an mrta-solution/1 against its mrta-instance/1 with the one evaluator: "
        "feasibility, every violation, and the eq. 4 breakdown per robot; exit 1 if "
        "infeasible. Warns when the solution names another instance.",
        epilog=EXAMPLES,
    )
    p.add_argument("instance", help="mrta-instance/1 JSON file")
    p.add_argument("solution", help="mrta-solution/1 JSON file")
    p.add_argument("--json", action="store_true", help="print the full breakdown as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from mrta_opt.commands.options import load_instance

    inst = load_instance(args.instance)
    sol = Solution.load(args.solution)
    if sol.instance and inst.name and sol.instance != inst.name:
        print(
            f"mrta evaluate: warning: {args.solution} is a solution of instance {sol.instance!r}, "
            f"but {args.instance} is {inst.name!r}",
            file=sys.stderr,
        )
    ev = evaluate(inst, sol.routes)
    if args.json:
        print(dumps(ev.to_dict()), end="")
    else:
        print(
            f"objective {ev.objective:.6f}  reward {ev.reward:.6f}  activation {ev.activation_cost:.6f}  "
            f"distance_cost {ev.distance_cost:.6f}  tasks {ev.tasks_served}/{inst.n}  "
            f"robots {ev.robots_used}/{inst.m}"
        )
        for r in ev.per_robot:
            print(f"  {r.robot}: {len(r.tasks)} tasks, value {r.value:.6f}, distance {r.distance:.6f}")
        if abs(ev.objective - sol.objective) > 1e-6 * max(1.0, abs(ev.objective)):
            print(f"  note: the file claims objective {sol.objective:.6f}")
        print("feasible" if ev.feasible else f"INFEASIBLE ({len(ev.violations)} violations)")
        for v in ev.violations:
            print(f"  - {v.message}")
    return 0 if ev.feasible else 1
