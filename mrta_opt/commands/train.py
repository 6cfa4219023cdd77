"""``mrta train``: train the learned three-layer policy (needs torch: the ``learned`` extra)."""

from __future__ import annotations

import importlib.util
import shlex
import sys
from pathlib import Path

from mrta_opt import plugins
from mrta_opt.errors import InputError


EXAMPLES = """examples:
  mrta train --config learned/configs/three_layer/paper-static.toml -o runs/static
  mrta train --config learned/configs/three_layer/paper-static.toml -o runs/static --resume --episodes 2000
  mrta train --config learned/configs/three_layer/paper-static.toml -o runs/small --set hidden=64 \\
      --set 'n_tasks=[10, 20]'

Ctrl-C (SIGINT) or SIGTERM stops at the next step boundary after saving resume.pt, and says how to resume."""


def register(sub) -> None:
    p = sub.add_parser(
        "train",
        help="train the three-layer RL policy (needs torch)",
        description="Train the learned policy from a TOML config (needs the learned extra: pip "
        "install -c constraints.txt -e '.[learned]'); writes checkpoint.pt, "
        "metrics.csv and curve.png, resumable from resume.pt.",
        epilog=EXAMPLES,
    )
    p.add_argument(
        "--config", required=True, help="TOML training config (e.g. learned/configs/three_layer/paper-static.toml)"
    )
    p.add_argument(
        "-o", "--out", required=True, metavar="DIR", help="run directory (checkpoint, metrics.csv, curve.png)"
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out from its resume.pt (without --resume, a folder that holds a "
        "run is refused; with it, one with nothing to resume is)",
    )
    p.add_argument(
        "--episodes", type=int, default=None, help="override the config's episode count (nco: its step count)"
    )
    p.add_argument("--seed", type=int, default=None, help="override the config's seed")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="overrides",
        help="override one config field (repeatable); VALUE is a TOML value (64, 1e-4, true, "
        '[10, 20], "dynamic"; a bare word is a string), checked like the file\'s',
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress (a labelled bar on a terminal, else a heartbeat line a minute)",
    )
    p.set_defaults(func=run)


#: entry-point group through which packages offer trainers (``learned`` registers
#: ``three-layer`` and ``nco``); a config's ``method`` names one, three-layer by default
TRAINERS = plugins.TRAINERS


def run(args) -> int:
    if importlib.util.find_spec("torch") is None:
        raise InputError(
            "train", "needs torch; install the learned extra: pip install -c constraints.txt -e '.[learned]'"
        )
    args.config = moved_config(args.config)
    method = _method(args.config) or "three-layer"
    found = plugins.entry_points(TRAINERS)
    if method not in found:
        known = (
            ", ".join(sorted(found))
            or "none: install the learned extra (pip install -c constraints.txt -e '.[learned]')"
        )
        raise InputError(f"{args.config}:method", f"no trainer {method!r} (known: {known})")
    trainer = plugins.load(found[method], kind="trainer", name=method, field="train")
    out = Path(args.out)
    for p in (out, *out.parents):  # the run directory, or the first of its parents that exists
        if p.exists():
            if not p.is_dir():
                raise InputError("--out", f"{p} exists and is not a directory")
            break
    overrides = parse_overrides(args.overrides)
    command = "mrta " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv else "mrta train"
    # guard: refuse to replace a run or to --resume nothing, never rewrite the input config,
    # and turn SIGINT / SIGTERM into a saved resume point (library callers leave these off)
    res = trainer(
        config=args.config,
        out=args.out,
        resume=args.resume,
        steps=args.episodes,
        seed=args.seed,
        progress=not args.quiet,
        command=command,
        overrides=overrides,
        guard=True,
    )
    if isinstance(res, tuple):  # (what to say, exit status): the run was interrupted
        line, status = res
        print(f"mrta: {line}; resume with {resume_command(args)}", file=sys.stderr)
        return int(status)
    print(res)
    return 0


def moved_config(path: str) -> str:
    """A committed config named by its path from before the per-method folders
    (``learned/configs/NAME.toml``, now ``learned/configs/<method>/NAME.toml``): the one file of
    that name one folder down, said on stderr; any other path as given."""
    p = Path(path)
    if p.exists() or p.parent.name != "configs" or p.suffix != ".toml" or not p.parent.is_dir():
        return path
    hits = sorted(p.parent.glob(f"*/{p.name}"))
    if len(hits) != 1:
        return path
    print(f"mrta: {path} moved to {hits[0]} (configs are in one folder per method)", file=sys.stderr)
    return str(hits[0])


def resume_command(args) -> str:
    """The ``mrta train`` line that continues this run (its config, -o, overrides and --resume)."""
    words = ["mrta", "train", "--config", args.config, "-o", args.out, "--resume"]
    for flag, value in (("--episodes", args.episodes), ("--seed", args.seed)):
        if value is not None:
            words += [flag, str(value)]
    for item in args.overrides:
        words += ["--set", item]
    return " ".join(shlex.quote(w) for w in words)


def parse_overrides(items: list[str]) -> dict[str, object]:
    """``--set key=value`` arguments as a dict; VALUE is parsed as a TOML value, a bare word
    that is not one (``env=dynamic``) as a string. Unknown keys are the trainer's config's to
    refuse (naming them)."""
    import re
    import tomllib

    out: dict[str, object] = {}
    for item in items:
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", key):
            raise InputError("--set", f"expected KEY=VALUE with a config field name as KEY, got {item!r}"[:200])
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            if not re.fullmatch(r"[A-Za-z0-9_.+-]+", text.strip()):
                raise InputError(
                    f"--set {key}", f"not a TOML value: {text!r} (quote strings: {key}='\"...\"')"[:200]
                ) from None
            value = text.strip()
        out[key] = value
    return out


def _method(path: str) -> str | None:
    """The config's ``method`` (e.g. ``nco``), or None for the three-layer configs."""
    from mrta_opt.io import read_toml

    data = read_toml(path)
    method = data.get("method")
    return method if isinstance(method, str) else None
