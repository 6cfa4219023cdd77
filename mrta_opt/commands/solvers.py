"""``mrta solvers``: list registered solvers, or one solver's parameters (``--params NAME``)."""

from mrta_opt import plugins
from mrta_opt.errors import InputError
from mrta_opt.solvers import registry

EXAMPLES = """examples:
  mrta solvers
  mrta solvers --params ga        # the fields --params '{"ga": {...}}' and solve --params accept"""


def register(sub) -> None:
    p = sub.add_parser(
        "solvers",
        help="list registered solvers with one-line descriptions",
        description="List the registered solvers (built-ins and plugins) with one line each; "
        "those that cannot run here say what to install.",
        epilog=EXAMPLES,
    )
    p.add_argument(
        "--params",
        default=None,
        metavar="NAME",
        help="print the parameters of solver NAME: field, type, default and meaning",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    if args.params:
        return _params(args.params)
    rows = registry.describe()
    width = max(len(n) for n, _ in rows)
    for name, desc in rows:
        print(f"{name:<{width}}  {desc}")
    return 0


def _params(name: str) -> int:
    from mrta_opt.solvers.params_doc import field_docs

    cat = registry.names()
    if name not in cat:
        raise InputError("--params", f"unknown solver {name!r} (known: {', '.join(cat)})")
    cls = plugins.load(registry.catalogue()[name].target, kind="solver", name=name, field="--params")
    docs = field_docs(cls.params_type)
    print(f"{name}: {cls.description}")
    doc = (cls.params_type.__doc__ or "").strip()
    auto = doc.startswith(cls.params_type.__name__ + "(")  # the dataclass's generated signature
    print(
        f"parameters ({cls.params_type.__name__}; override with --params JSON)"
        + (f": {' '.join(doc.split())}" if doc and not auto else "")
    )
    if not docs:
        print("  (none)")
        return 0
    head = ("field", "type", "default")
    rows = [(d.name, d.type, d.default) for d in docs]
    w = [max(len(r[i]) for r in [head, *rows]) for i in range(3)]
    print("  " + "  ".join(h.ljust(w[i]) for i, h in enumerate(head)) + "  meaning")
    for d, r in zip(docs, rows):
        print("  " + "  ".join(c.ljust(w[i]) for i, c in enumerate(r)) + f"  {d.meaning}".rstrip())
    return 0
