"""``mrta solvers``: list registered solvers."""

from mrta_opt.solvers import registry


def register(sub) -> None:
    p = sub.add_parser("solvers", help="list registered solvers with one-line descriptions")
    p.set_defaults(func=run)


def run(args) -> int:
    rows = registry.describe()
    width = max(len(n) for n, _ in rows)
    for name, desc in rows:
        print(f"{name:<{width}}  {desc}")
    return 0
