"""``mrta solve``: run one solver on one instance and write ``mrta-solution/1``."""

import sys

from mrta_opt.errors import InputError
from mrta_opt.io import dumps, loads, refuse_overwrite
from mrta_opt.solvers.deadline import stop_message
from mrta_opt.solvers.run import solve


EXAMPLES = """examples:
  mrta solve instances/tiny/uniform-n6-m2-k3-s0.json --solver cpsat -o sol.json
  mrta solve inst.json --solver ga --time-limit 5 --seed 3 --params '{"population": 100}'
  mrta solve inst.json --solver greedy > sol.json      # no -o: the solution JSON on stdout"""


def register(sub) -> None:
    p = sub.add_parser(
        "solve",
        help="solve an instance with a registered solver",
        description="Run one registered solver (see `mrta solvers`) on one mrta-instance/1 file "
        "and write its mrta-solution/1, scored by the evaluator; exit 1 if the "
        "plan is infeasible.",
        epilog=EXAMPLES,
    )
    p.add_argument("instance", help="mrta-instance/1 JSON file")
    p.add_argument("--solver", required=True, help="registered solver name (see `mrta solvers`)")
    p.add_argument("--time-limit", type=float, default=10.0, help="seconds")
    p.add_argument("--seed", type=int, default=0, help="the run's seed (solvers with randomness)")
    p.add_argument(
        "--params", default=None, help="JSON object of solver parameter overrides (fields: mrta solvers --params NAME)"
    )
    p.add_argument(
        "-o",
        "--out",
        "--output",
        dest="output",
        default=None,
        metavar="PATH",
        help="write the solution here (default, or '-': stdout)",
    )
    p.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        help="the back-end's own log on stderr (solvers with a `log` parameter: ortools, pyvrp, "
        "milp, cpsat); the same as --params '{\"log\": true}'",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from mrta_opt.commands.options import load_instance

    from mrta_opt.fields import time_limit

    time_limit(args.time_limit, "--time-limit")
    if args.output == "-":  # stdout, as without -o
        args.output = None
    inst = load_instance(args.instance)
    refuse_overwrite(args.output, {"instance": args.instance})
    params = loads(args.params, source="--params") if args.params else None
    if params is not None and not isinstance(params, dict):
        raise InputError("--params", "expected a JSON object")
    if args.verbose:
        params = verbose_params(args.solver, params)
    sol, result = solve(args.solver, inst, time_limit=args.time_limit, seed=args.seed, params=params)
    note = stop_message(sol.solver, result.info)
    if note:
        print(note, file=sys.stderr)
    if args.output:
        sol.dump(args.output)
        status = "optimal" if sol.optimal else ("feasible" if sol.feasible else "INFEASIBLE")
        print(f"{args.solver}: objective {sol.objective:.6g} ({status}) in {sol.runtime_s:.2f}s -> {args.output}")
    else:
        print(dumps(sol.to_dict()), end="")
    return 0 if sol.feasible else 1


def verbose_params(solver: str, params: dict | None) -> dict | None:
    """``params`` with ``log = true`` where the solver has that field (one note on stderr where not)."""
    import dataclasses
    import sys

    from mrta_opt.solvers import registry

    ptype = registry.get(solver).params_type
    if ptype is not None and dataclasses.is_dataclass(ptype) and "log" in {f.name for f in dataclasses.fields(ptype)}:
        return {"log": True, **(params or {})}
    print(
        f"mrta solve: --verbose: {solver} has no back-end log (solvers with one: ortools, pyvrp, milp, cpsat)",
        file=sys.stderr,
    )
    return params
