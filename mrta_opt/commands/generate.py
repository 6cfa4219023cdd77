"""``mrta generate``: a set of instances of one family, one JSON per seed plus manifest.json."""

import sys

from mrta_opt.errors import InputError
from mrta_opt.generate import FAMILIES, generate_set, parse_seeds
from mrta_opt.io import loads


def register(sub) -> None:
    p = sub.add_parser("generate", help="generate instances of a named family",
                       description="families: " + "; ".join(f"{k} ({f.description})" for k, f in FAMILIES.items()))
    p.add_argument("--family", required=True, help=f"one of: {', '.join(FAMILIES)}")
    p.add_argument("--n", type=str, default=None, help="tasks (default: the family's)")
    p.add_argument("--m", type=str, default=None, help="robots (default: the family's)")
    p.add_argument("--k", type=str, default=None, help="resources (default: the family's, 3 or 4)")
    p.add_argument("--seeds", default="0", help='e.g. "0-9", "3" or "0,2,5" (default 0)')
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="family option override, VALUE as JSON (repeatable), e.g. supply=0.5")
    p.add_argument("--out", required=True, help="output directory")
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
    seeds = parse_seeds(args.seeds)
    manifest = generate_set(args.family, _int(args.n, "--n"), _int(args.m, "--m"), _int(args.k, "--k"),
                            seeds, args.out, **options)
    print(f"{args.family}: wrote {len(seeds)} instances; {args.out} now holds {len(manifest['instances'])}",
          file=sys.stderr)
    return 0
