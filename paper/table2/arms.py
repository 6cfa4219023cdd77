"""The rows of a set: the classical solvers / policies a budget runs, and the learned arms' trained
checkpoints (a seed still training is left out, and said so)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from paper.table2.spec import LEARNED_ARMS, LEARNED_PARAMS, Method, SetSpec, Settings


def default_runs_dir(budget: Any, s: Settings, root: Path) -> Path:
    """Where the training queue put the checkpoints: the budget's ``runs_dir`` when it has
    one, else ``runs/<budget name>``; relative to ``root`` (the checkout the table is built in)."""
    d = getattr(budget, "runs_dir", None)
    p = Path(d) if d else Path("runs") / s.name
    return p if p.is_absolute() else root / p


def classical_methods(spec: SetSpec, s: Settings) -> list[Method]:
    """The runner's solvers / policies on ``spec`` under ``s`` (learned arms excluded)."""
    reuse = spec.reused and s.reuse_full
    out: list[Method] = []
    if spec.kind == "static":
        if reuse:  # reports/full: 10 s per solve, seed 0, §5.3 defaults
            for name in (*s.static_solvers, *s.exact):
                out.append(Method(name, name, {}, 10.0, (0,), "exact" if name in s.exact else "baseline", "full"))
            out.append(
                Method(
                    "three-layer (committed paper-static.pt)",
                    "three-layer",
                    {},
                    10.0,
                    (0,),
                    "learned",
                    "full",
                    "the checkpoint committed before this issue (packing decode)",
                )
            )
            return out
        for name in s.static_solvers:
            if name in ("ga", "pso"):
                out.append(
                    Method(name, name, dict(s.meta_params.get(name, {})), s.meta_limit, s.meta_seeds, "baseline")
                )
            elif name in ("ortools", "pyvrp"):
                out.append(Method(name, name, {}, s.static_limit, (0,), "baseline"))
            else:
                out.append(Method(name, name, {}, s.quick_limit, (0,), "baseline"))
        out += [Method(name, name, {}, s.exact_limit, (0,), "exact") for name in s.exact]
        return out
    full_dyn = ("auction", "nco", "rolling:ga", "rolling:greedy", "rolling:ortools", "rolling:pyvrp")
    for name in s.dynamic_policies:
        out.append(
            Method(
                name,
                name,
                {},
                1.0 if reuse else s.round_limit,
                (0,),
                "baseline",
                "full" if reuse and name in full_dyn else "own",
            )
        )
    if reuse:
        out.append(
            Method(
                "three-layer (committed paper-dynamic.pt)",
                "three-layer",
                {},
                1.0,
                (0,),
                "learned",
                "full",
                "the checkpoint committed before this issue",
            )
        )
    return out


def checkpoints(runs_dir: Path, env: str, arm: str) -> list[tuple[int, Path]]:
    """(training seed, checkpoint) of one arm, by seed."""
    folder = runs_dir / f"table2-{env}" / arm
    out = []
    for p in folder.glob("seed*/checkpoint.pt"):
        m = re.fullmatch(r"seed(\d+)", p.parent.name)
        if m:
            out.append((int(m.group(1)), p))
    return sorted(out)


def training_state(ckpt: Path) -> tuple[int, int] | None:
    """(episodes done, episodes asked) of the training queue's run beside a checkpoint: its
    ``spec.json`` asks, its ``run.json`` says what is done (none yet: 0). None when the folder
    has no ``spec.json`` (a checkpoint put there by hand counts as final)."""
    try:
        asked = int(json.loads((ckpt.parent / "spec.json").read_text(encoding="utf-8"))["config"]["episodes"])
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, TypeError):
        return 0, 1  # being written: not final
    try:
        done = int(json.loads((ckpt.parent / "run.json").read_text(encoding="utf-8"))["episodes_done"])
    except (OSError, ValueError, KeyError, TypeError):
        done = 0
    return done, asked


def training_note(ckpt: Path) -> str:
    """What the training run asked (episodes, the Global layer's decode, the reward scale),
    from its spec.json; '' without one."""
    try:
        cfg = json.loads((ckpt.parent / "spec.json").read_text(encoding="utf-8"))["config"]
    except (OSError, ValueError, KeyError, TypeError):
        return ""
    keys = ("episodes", "global_decode", "reward_scale", "dynamic_scale", "alpha")
    return "trained: " + ", ".join(f"{k} {cfg[k]}" for k in keys if k in cfg)


def path_param(p: Path, root: Path) -> str:
    """A path as the ``checkpoint`` param (and in the table's notes): relative to ``root`` (a
    resolved folder: the checkout) when inside it."""
    p = p.resolve()
    try:
        return str(p.relative_to(root))
    except ValueError:
        return str(p)


def learned_methods(spec: SetSpec, s: Settings, runs_dir: Path, root: Path) -> list[tuple[str, list[Method], str]]:
    """(arm, one Method per trained seed, note) for each learned arm of the set's env; a seed
    still training (its run.json short of its spec.json's episodes) is left out, and said so."""
    out = []
    for arm in LEARNED_ARMS[spec.env]:
        ms, partial = [], []
        for seed, p in checkpoints(runs_dir, spec.env, arm):
            state = training_state(p)
            if state is not None and state[0] < state[1]:
                partial.append(f"seed{seed} still training ({state[0]} of {state[1]} episodes): not evaluated")
                continue
            ms.append(
                Method(
                    arm,
                    arm,
                    {**LEARNED_PARAMS.get(arm, {}), "checkpoint": path_param(p, root)},
                    s.quick_limit if spec.kind == "static" else s.round_limit,
                    (0,),
                    "learned",
                    "own",
                    f"seed{seed}",
                )
            )
        notes = (
            [] if spec.calibrated else [f"zero-shot: trained on paper-table2{'-dynamic' if spec.env == 'B' else ''}"]
        )
        if ms:
            notes.append(training_note(root / ms[0].params["checkpoint"]))
        out.append((arm, ms, "; ".join(x for x in notes + partial if x)))
    return out
