"""Held-out evaluation of one checkpoint: the metrics every figure and claim reads.

Instances: seeds ``0..count-1`` of the family (training draws seeds >= 1e6,
:data:`learned.three_layer.episodes.TRAIN_SEED_BASE`), at the budget's sizes. Env A: one plan per
instance (greedy decoding), scored by the evaluator; Env B: one simulator episode per
instance (seed = the instance's seed). Metrics, means over the instances:

- ``objective``: the final return, eq. 4 (rewards − activation − distance cost);
- ``return``: rewards − activation costs (Table 2's "return", no movement cost);
- ``dis_cost``: distance cost; ``tasks_done``; ``robots`` (robots deployed);
- ``cost_per_task``: dis_cost / tasks_done of each instance (0 tasks: not counted).

Three-layer checkpoints (``three-layer``, ``two-stage``) are loaded directly so the Sequence
layer can be swapped (``variant``: ``pointer``, ``insertion`` or ``none`` = execute in pick
order); the other methods go through their registered solver (Env A) or simulator policy (Env B) with
``params.checkpoint``.
"""

from __future__ import annotations

import math
import statistics
from pathlib import Path
from typing import Any, Sequence


from mrta_opt.generate import FAMILIES, generate
from mrta_opt.instance import Instance

METRICS = ("objective", "return", "dis_cost", "tasks_done", "robots", "cost_per_task")
#: How a three-layer checkpoint can be evaluated: "default" (its config's decode and Sequence
#: layer: the pointer network where that is "auto" and its checkpoint exists), another Sequence
#: layer ("pointer", "insertion", "none" = pick order), or "pack" (the capacity-aware packing
#: decode of the Global layer, a named variant; the paper's is argmax of π).
VARIANTS = ("default", "pointer", "insertion", "none", "pack")
#: Methods whose checkpoints are three-layer checkpoints, loaded directly (the two-stage
#: baseline is a three-layer configuration: learned/two_stage/__init__.py).
DIRECT = ("three-layer", "two-stage")


def family_k(family: str) -> int:
    return FAMILIES[family].k


def instances(family: str, count: int, sizes: tuple[int, int] | None = None) -> list[Instance]:
    """Held-out instances: seeds 0..count-1 of ``family`` (its default sizes unless ``sizes``)."""
    n, m = sizes if sizes else (None, None)
    return [generate(family, n=n, m=m, seed=s) for s in range(count)]


def three_layer_policy(checkpoint: str | Path, variant: str = "default"):
    """The three-layer policy of ``checkpoint`` with the Sequence layer ``variant``."""
    from learned.three_layer.plugin import load_policy

    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    if variant == "pack":
        return load_policy(checkpoint, decode="pack")
    return load_policy(checkpoint, sequencer="auto" if variant == "default" else variant)


#: Where a method's solver / simulator policy lives when the installed entry points predate it
#: (an editable install not yet refreshed).
FALLBACK = {"sac-flat": ("learned.sac_flat.plugin:SacFlatSolver", "learned.sac_flat.plugin:sac_flat_policy")}


def _load(target: str):
    from importlib import import_module

    mod, _, attr = target.partition(":")
    return getattr(import_module(mod), attr)


def _solver(method: str):
    from mrta_opt.solvers import registry

    if method in registry.names() or method not in FALLBACK:
        return method
    return _load(FALLBACK[method][0])()


def _dynamic_policy(method: str, checkpoint: str | Path, time_limit: float):
    from mrta_opt.dynamic import registry

    params = {"checkpoint": str(checkpoint)}
    if method in registry.names() or method not in FALLBACK:
        return registry.make_policy(method, time_limit=time_limit, params=params)
    return _load(FALLBACK[method][1])(time_limit=time_limit, params=params)


def _row(objective: float, reward: float, activation: float, dis: float, tasks: int, robots: int) -> dict[str, float]:
    return {
        "objective": objective,
        "return": reward - activation,
        "dis_cost": dis,
        "tasks_done": float(tasks),
        "robots": float(robots),
        "cost_per_task": dis / tasks if tasks else math.nan,
    }


def evaluate(
    method: str,
    checkpoint: str | Path,
    insts: Sequence[Instance],
    *,
    dynamic: bool,
    variant: str = "default",
    time_limit: float = 60.0,
) -> dict[str, float]:
    """Means of :data:`METRICS` over ``insts`` (plus ``instances``), the plans checked feasible."""
    from mrta_opt.evaluator import evaluate as score, evaluate_indices

    rows = []
    direct = method in DIRECT
    if direct:
        policy = three_layer_policy(checkpoint, variant)
    for seed, inst in enumerate(insts):  # held-out instance i has seed i (instances())
        if dynamic:
            from mrta_opt.dynamic.simulator import simulate

            if not direct:
                policy = _dynamic_policy(method, checkpoint, time_limit)
            r = simulate(inst, policy, seed=seed)
            rows.append(
                _row(r.return_, r.reward, r.activation_cost, r.distance_cost, r.tasks_completed, r.robots_deployed)
            )
            continue
        if direct:
            ev = evaluate_indices(inst, policy.plan(inst, mode="greedy").routes)
        else:
            from mrta_opt.solvers.run import solve

            sol, _ = solve(_solver(method), inst, time_limit=time_limit, seed=0, params={"checkpoint": str(checkpoint)})
            ev = score(inst, sol.routes)
        if not ev.feasible:
            raise AssertionError(f"{method} on {inst.name}: infeasible plan ({ev.violations[0].message})")
        rows.append(
            _row(ev.objective, ev.reward, ev.activation_cost, ev.distance_cost, ev.tasks_served, ev.robots_used)
        )
    out: dict[str, Any] = {"instances": len(rows)}
    for key in METRICS:
        vals = [r[key] for r in rows if not math.isnan(r[key])]
        out[key] = statistics.fmean(vals) if vals else math.nan
    return out
