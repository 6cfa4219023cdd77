"""``mrta generate``: a set of instances of one family, one JSON per seed plus manifest.json."""

import sys

from mrta_opt.errors import InputError
from mrta_opt.commands import options as cli_options
from mrta_opt.generate import FAMILIES, generate_set
from mrta_opt.io import loads


EXAMPLES = """examples:
  mrta generate --family uniform --n 12 --m 4 --k 3 --seeds 0-4 -o /tmp/u12
  mrta generate --family clustered --n 50 --m 10 --n-seeds 3 -o sets/mid
  mrta generate --family limited-robots --seeds 0,2 --option supply=0.5 -o sets/lr

A folder may hold several calls (manifest.json lists every instance and the call that made it);
the same family, sizes, options and seed always give the same instance."""


def register(sub) -> None:
    p = sub.add_parser(
        "generate",
        help="generate instances of a named family",
        description="Write one mrta-instance/1 JSON per seed plus manifest.json.\n\nfamilies:\n"
        + "\n".join(f"  {k}: {f.description}" for k, f in FAMILIES.items()),
        epilog=EXAMPLES,
    )
    p.add_argument("--family", required=True, help=f"one of: {', '.join(FAMILIES)}")
    p.add_argument("--n", type=str, default=None, help="tasks (default: the family's)")
    p.add_argument("--m", type=str, default=None, help="robots (default: the family's)")
    p.add_argument("--k", type=str, default=None, help="resources (default: the family's, 3 or 4)")
    cli_options.add_seeds(p, default="0")
    p.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="family option override, VALUE as JSON (repeatable), e.g. supply=0.5",
    )
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="output directory")
    p.set_defaults(func=run)


def _int(text, flag):
    if text is None:
        return None
    try:
        return int(text)
    except ValueError:
        raise InputError(flag, f"expected an integer, got {text!r}") from None


def run(args) -> int:
    if args.family not in FAMILIES:
        raise InputError("--family", f"unknown family {args.family!r} (known: {', '.join(FAMILIES)})")
    options = {}
    for item in args.option:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InputError("--option", f"expected KEY=VALUE, got {item!r}")
        options[key] = loads(value, source=f"--option {key}")
    seeds = cli_options.seeds(args)
    manifest = generate_set(
        args.family, _int(args.n, "--n"), _int(args.m, "--m"), _int(args.k, "--k"), seeds, args.out, **options
    )
    print(
        f"{args.family}: wrote {len(seeds)} instances; {args.out} now holds {len(manifest['instances'])}",
        file=sys.stderr,
    )
    return 0
