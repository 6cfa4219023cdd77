"""Options every ``mrta`` command spells the same way (not a subcommand itself).

- ``--seed N``: the one seed of a single run (``solve``, ``simulate``, ``train``).
- ``--seeds SPEC``: a set of seeds, everywhere: a range ``0-9``, a list ``0,3,5``, one seed
  ``3``, or a mix ``0-2,7`` (``generate``, ``bench``, ``demo``).
- ``--n-seeds N``: seeds ``0..N-1`` (the same as ``--seeds 0-(N-1)``).
- ``-o/--out PATH``: where a command writes its output (a file or a folder, per command).
"""

from __future__ import annotations

import argparse
import sys

from mrta_opt.errors import InputError

SEEDS_HELP = 'a range "0-9", a list "0,3,5", one seed "3", or a mix "0-2,7"'


def add_seeds(p: argparse.ArgumentParser, *, default: str = "0", legacy_list: bool = False) -> None:
    """``--seeds SPEC`` / ``--n-seeds N`` (mutually exclusive); ``legacy_list`` also accepts
    the old ``--seed-list A,B`` spelling of ``--seeds``."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--seeds", default=None, metavar="SPEC", help=f"seeds: {SEEDS_HELP} (default: {default})")
    g.add_argument("--n-seeds", type=int, default=None, metavar="N", help="seeds 0..N-1 (instead of --seeds)")
    if legacy_list:
        g.add_argument("--seed-list", default=None, help=argparse.SUPPRESS)
    p.set_defaults(seeds_default=default)


def seeds(args: argparse.Namespace, *, prog: str = "mrta") -> list[int]:
    """The seeds that ``add_seeds`` options name."""
    from mrta_opt.generate import parse_seeds

    if getattr(args, "n_seeds", None) is not None:
        if args.n_seeds < 1:
            raise InputError("--n-seeds", f"expected at least 1, got {args.n_seeds}")
        if args.n_seeds > 100_000:
            raise InputError("--n-seeds", f"at most 100000 seeds, got {args.n_seeds}")
        return list(range(args.n_seeds))
    legacy = getattr(args, "seed_list", None)
    if legacy is not None:
        try:
            return parse_seeds(legacy)
        except InputError as exc:
            raise InputError("--seed-list", exc.problem) from None
    if args.seeds is None:
        return parse_seeds(args.seeds_default)
    text = args.seeds.strip()
    if text.isdigit() and int(text) > 0 and getattr(args, "_seeds_note", False):
        print(
            f"{prog}: --seeds {text} is seed {text} alone (as in generate); for seeds 0-{int(text) - 1} "
            f"use --n-seeds {text}",
            file=sys.stderr,
        )
    return parse_seeds(text)


def add_out(
    p: argparse.ArgumentParser,
    *,
    dest: str = "output",
    required: bool = False,
    default: str | None = None,
    help: str,
    legacy: tuple[str, ...] = (),
) -> None:
    """``-o/--out PATH`` (plus any older spelling in ``legacy``, e.g. ``--output``)."""
    p.add_argument("-o", "--out", *legacy, dest=dest, required=required, default=default, metavar="PATH", help=help)


def load_instance(path: str, *, what: str = "instance"):
    """:meth:`Instance.load`, with a hint for a VRPLIB file given where JSON is expected."""
    from pathlib import Path

    from mrta_opt.instance import Instance

    if Path(path).suffix.lower() in (".vrp", ".sol"):
        raise InputError(
            what,
            f"{path} is a VRPLIB file, not mrta-instance/1 JSON; convert it first: "
            f"mrta import-vrplib {path} -o {Path(path).stem}.json",
        )
    return Instance.load(path)
