"""``mrta export``: a solution as a VRPLIB ``.sol`` file."""

import sys

from mrta_opt.errors import InputError

EXAMPLES = """examples:
  mrta solve instances/cvrplib/P-n16-k8.json --solver pyvrp -o sol.json
  mrta export --sol sol.json instances/cvrplib/P-n16-k8.json -o P-n16-k8.sol
  mrta export --sol sol.json inst.json -o -            # the .sol text on stdout"""

DESCRIPTION = """Write an mrta-solution/1 as a VRPLIB .sol file (vrplib.write_solution), checked by
the evaluator first (only a feasible plan exports).

Numbering: customer c (c = 1..n) is task c-1 of the instance's tasks list (for an instance
from `mrta import-vrplib`, CVRPLIB's own numbers); the depot, node 0, is not written. One
"Route #r" line per robot that serves a task, in the instance's robot order; a comment line
("# robots: route 1 = A0, ...") names each route's robot, as each robot starts from its own
position in a multi-robot instance.

Cost: the evaluator's distance cost for a CVRP instance (one depot shared by every robot,
closed routes, one resource, no activation cost, as `mrta import-vrplib` makes them: it matches
CVRPLIB's published costs); otherwise the plan's objective (eq. 4, maximised). A comment line
says which. Comment lines start with '#', which VRPLIB readers skip."""


def register(sub) -> None:
    p = sub.add_parser(
        "export", help="write a solution as a VRPLIB .sol file", description=DESCRIPTION, epilog=EXAMPLES
    )
    p.add_argument("instance", help="mrta-instance/1 JSON file the solution is for")
    p.add_argument("--sol", required=True, metavar="SOLUTION", help="mrta-solution/1 JSON file")
    p.add_argument("-o", "--out", dest="output", required=True, metavar="PATH", help="the .sol file ('-': stdout)")
    p.set_defaults(func=run)


def run(args) -> int:
    from mrta_opt.commands.options import load_instance
    from mrta_opt.io import refuse_overwrite
    from mrta_opt.solution import Solution
    from mrta_opt.vrplib_export import solution_text, write_solution

    if args.output != "-":
        refuse_overwrite(args.output, {"instance": args.instance, "solution": args.sol})
    inst = load_instance(args.instance)
    sol = Solution.load(args.sol)
    if sol.instance and inst.name and sol.instance != inst.name:
        raise InputError(
            "--sol", f"{args.sol} is a solution of instance {sol.instance!r}, but {args.instance} is {inst.name!r}"
        )
    if args.output == "-":
        text, _ = solution_text(inst, sol.routes, source=args.sol)
        sys.stdout.write(text)
        return 0
    ev = write_solution(args.output, inst, sol.routes, source=args.sol)
    print(
        f"exported {sol.solver}'s plan of {inst.name}: {ev.robots_used} routes, {ev.tasks_served}/{inst.n} "
        f"tasks -> {args.output}",
        file=sys.stderr,
    )
    return 0
