"""``mrta train``: train the learned three-layer policy (needs torch: the ``learned`` extra)."""

from __future__ import annotations

import importlib.util
import shlex
import sys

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
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="run directory (checkpoint, metrics.csv, curve.png)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its resume.pt")
    p.add_argument("--episodes", type=int, default=None, help="override the config's episode count (nco: its step count)")
    p.add_argument("--seed", type=int, default=None, help="override the config's seed")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    if importlib.util.find_spec("torch") is None:
        raise InputError("train", "needs torch; install the learned extra: "
                                  "pip install -c constraints.txt -e '.[learned]'")
    if _method(args.config) == "nco":
        return _train_nco(args)
    from learned.config import TrainConfig  # lazy: mrta_opt itself never imports torch
    from learned.train import train

    cfg = TrainConfig.from_toml(args.config)
    overrides = {k: v for k, v in (("episodes", args.episodes), ("seed", args.seed)) if v is not None}
    if overrides:
        cfg = TrainConfig.from_dict({**cfg.to_dict(), **overrides}, source="--episodes/--seed")
    command = "mrta " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv else "mrta train"
    res = train(cfg, args.out, resume=args.resume, progress=not args.quiet, command=command)
    ev = res["last_eval"]
    tail = f", held-out greedy objective {ev['eval/objective_greedy']:.2f}" if ev else ""
    print(f"trained {res['episodes'] - res['started_at']} episodes ({res['started_at']} -> {res['episodes']}) "
          f"in {res['wall_s']:.0f}s{tail} -> {args.out}/checkpoint.pt")
    return 0


def _method(path: str) -> str | None:
    """The config's ``method`` (``nco``), or None for the three-layer configs."""
    import tomllib
    from pathlib import Path

    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(str(path), "no such file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(str(path), f"malformed TOML: {exc}") from None
    method = data.get("method")
    return method if isinstance(method, str) else None


def _train_nco(args) -> int:
    from learned.nco.config import NcoConfig
    from learned.nco.train import train

    cfg = NcoConfig.from_toml(args.config)
    overrides = {k: v for k, v in (("steps", args.episodes), ("seed", args.seed)) if v is not None}
    if overrides:
        cfg = NcoConfig.from_dict({**cfg.to_dict(), **overrides}, source="--episodes/--seed")
    res = train(cfg, args.out, resume=args.resume, progress=not args.quiet)
    print(f"trained {res['steps'] - res['started_at']} steps ({res['started_at']} -> {res['steps']}), "
          f"{res['instances']} instances in {res['wall_s']:.0f}s -> {args.out}/checkpoint.pt")
    return 0
