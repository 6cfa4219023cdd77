"""``mrta import-vrplib``: CVRP (VRPLIB ``.vrp``) files to ``mrta-instance/1``."""

import sys

from mrta_opt.errors import InputError
from mrta_opt.io import dumps, refuse_overwrite
from mrta_opt.vrplib_import import import_set, import_vrplib


EXAMPLES = """examples:
  mrta import-vrplib P-n16-k8.vrp -o p16.json
  mrta import-vrplib cvrplib/*.vrp --out-dir instances/cvrplib    # with best_known.json from the .sol files"""


def register(sub) -> None:
    p = sub.add_parser(
        "import-vrplib",
        help="convert VRPLIB CVRP files to mrta-instance/1 JSON",
        description="Convert VRPLIB CVRP files (.vrp) to mrta-instance/1: one depot, closed "
        "routes, forced service, K = 1, legs rounded as TSPLIB EUC_2D, so published "
        "optima carry over.",
        epilog=EXAMPLES,
    )
    p.add_argument("files", nargs="+", metavar="FILE.vrp")
    p.add_argument(
        "-o",
        "--out",
        "--output",
        dest="output",
        default=None,
        metavar="PATH",
        help="write the one instance here (default, or '-': stdout)",
    )
    p.add_argument(
        "--out-dir",
        default=None,
        help="import every FILE into this directory with manifest.json and, from .sol files "
        "beside them, best_known.json",
    )
    p.add_argument("--name", default=None, help="instance name (default: the file's NAME)")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.output == "-":  # stdout, as without -o
        args.output = None
    if args.out_dir:
        if args.output or args.name:
            raise InputError("--out-dir", "cannot be combined with -o/--name")
        manifest = import_set(args.files, args.out_dir)
        print(f"imported {len(manifest['instances'])} instances -> {args.out_dir}", file=sys.stderr)
        return 0
    if len(args.files) != 1:
        raise InputError("files", "give one file (or use --out-dir for several)")
    refuse_overwrite(args.output, {"input": args.files[0]})
    inst = import_vrplib(args.files[0], name=args.name)
    if args.output:
        inst.dump(args.output)
        print(
            f"imported {inst.name}: {inst.n} tasks, {inst.m} robots, K = {inst.k}, "
            f"distance_rounding {inst.distance_rounding} -> {args.output}",
            file=sys.stderr,
        )
    else:
        print(dumps(inst.to_dict()), end="")
    return 0
