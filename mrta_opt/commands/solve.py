"""``mrta solve``: run one solver on one instance and write ``mrta-solution/1``."""

import json

from mrta_opt.errors import InputError
from mrta_opt.instance import Instance
from mrta_opt.io import dumps, loads
from mrta_opt.solvers.run import solve


def register(sub) -> None:
    p = sub.add_parser("solve", help="solve an instance with a registered solver")
    p.add_argument("instance", help="mrta-instance/1 JSON file")
    p.add_argument("--solver", required=True, help="registered solver name (see `mrta solvers`)")
    p.add_argument("--time-limit", type=float, default=10.0, help="seconds (default 10)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--params", default=None, help="JSON object of solver parameter overrides")
    p.add_argument("-o", "--output", default=None, help="write the solution here (default: stdout)")
    p.set_defaults(func=run)


def run(args) -> int:
    inst = Instance.load(args.instance)
    params = loads(args.params, source="--params") if args.params else None
    if params is not None and not isinstance(params, dict):
        raise InputError("--params", "expected a JSON object")
    sol, _ = solve(args.solver, inst, time_limit=args.time_limit, seed=args.seed, params=params)
    if args.output:
        sol.dump(args.output)
        status = "optimal" if sol.optimal else ("feasible" if sol.feasible else "INFEASIBLE")
        print(f"{args.solver}: objective {sol.objective:.6g} ({status}) in {sol.runtime_s:.2f}s -> {args.output}")
    else:
        print(dumps(sol.to_dict()), end="")
    return 0 if sol.feasible else 1
