"""``mrta train``: train the learned three-layer policy (needs torch: the ``learned`` extra)."""

from __future__ import annotations

import importlib.util
import shlex
import sys
from pathlib import Path

from mrta_opt.errors import InputError


EXAMPLES = """examples:
  mrta train --config learned/configs/paper-static.toml -o runs/static
  mrta train --config learned/configs/paper-static.toml -o runs/static --resume --episodes 2000"""


def register(sub) -> None:
    p = sub.add_parser("train", help="train the three-layer RL policy (needs torch)",
                       description="Train the learned policy from a TOML config (needs the learned extra: pip "
                                   "install -c constraints.txt -e '.[learned]'); writes checkpoint.pt, "
                                   "metrics.csv and curve.png, resumable from resume.pt.", epilog=EXAMPLES)
    p.add_argument("--config", required=True, help="TOML training config (e.g. learned/configs/paper-static.toml)")
    p.add_argument("-o", "--out", required=True, metavar="DIR",
                   help="run directory (checkpoint, metrics.csv, curve.png)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its resume.pt")
    p.add_argument("--episodes", type=int, default=None,
                   help="override the config's episode count (nco: its step count)")
    p.add_argument("--seed", type=int, default=None, help="override the config's seed")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


#: entry-point group through which packages offer trainers (``learned`` registers
#: ``three-layer`` and ``nco``); a config's ``method`` names one, three-layer by default
TRAINERS = "mrta_opt.trainers"


def run(args) -> int:
    from importlib.metadata import entry_points

    if importlib.util.find_spec("torch") is None:
        raise InputError("train", "needs torch; install the learned extra: "
                                  "pip install -c constraints.txt -e '.[learned]'")
    method = _method(args.config) or "three-layer"
    found = {ep.name: ep for ep in entry_points(group=TRAINERS)}
    if method not in found:
        known = (", ".join(sorted(found))
                 or "none: install the learned extra (pip install -c constraints.txt -e '.[learned]')")
        raise InputError(f"{args.config}:method", f"no trainer {method!r} (known: {known})")
    try:
        trainer = found[method].load()
    except ImportError as exc:
        raise InputError("train", f"trainer {method!r} cannot be loaded ({exc})") from None
    out = Path(args.out)
    for p in (out, *out.parents):  # the run directory, or the first of its parents that exists
        if p.exists():
            if not p.is_dir():
                raise InputError("--out", f"{p} exists and is not a directory")
            break
    command = "mrta " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv else "mrta train"
    print(trainer(config=args.config, out=args.out, resume=args.resume, steps=args.episodes, seed=args.seed,
                  progress=not args.quiet, command=command))
    return 0


def _method(path: str) -> str | None:
    """The config's ``method`` (e.g. ``nco``), or None for the three-layer configs."""
    from mrta_opt.io import read_toml

    data = read_toml(path)
    method = data.get("method")
    return method if isinstance(method, str) else None
