"""Evaluate a trained policy on held-out static instances: eq. 4 return, distance cost,
tasks done, and per-decision latency (greedy and best-of-N), all scored by the evaluator.

``python -m learned.three_layer.evaluate CHECKPOINT [--seeds 0-9] [--family paper-static] [--samples 16]
[--dynamic]`` prints a JSON summary (means over the seeds per mode, and per-instance rows).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Sequence

import torch

from mrta_opt.evaluator import evaluate_indices
from mrta_opt.generate import generate, parse_seeds
from mrta_opt.instance import Instance
from mrta_opt.io import write_atomic
from learned.three_layer.policy import ThreeLayerPolicy


def evaluate_static(
    policy: ThreeLayerPolicy, instances: Sequence[Instance], *, mode: str = "greedy", n_samples: int = 16, seed: int = 0
) -> dict:
    """Means over ``instances`` plus per-instance rows; latency = wall time of ``plan``."""
    rows = []
    for inst in instances:
        t0 = time.perf_counter()
        plan = policy.plan(inst, mode=mode, n_samples=n_samples, seed=seed)
        dt = time.perf_counter() - t0
        ev = evaluate_indices(inst, plan.routes)
        if not ev.feasible:
            raise AssertionError(f"{inst.name}: infeasible plan: {ev.violations[0].message}")
        rows.append(
            {
                "instance": inst.name,
                "objective": ev.objective,
                "return": ev.reward - ev.activation_cost,
                "dis_cost": ev.distance_cost,
                "tasks_done": ev.tasks_served,
                "tasks": inst.n,
                "robots_used": ev.robots_used,
                "latency_s": dt,
            }
        )
    mean = lambda key: statistics.fmean(r[key] for r in rows)  # noqa: E731
    std = lambda key: statistics.pstdev(r[key] for r in rows)  # noqa: E731
    lat = sorted(r["latency_s"] for r in rows)
    return {
        "mode": mode,
        "n_samples": n_samples if mode == "sample" else 1,
        "instances": len(rows),
        "objective_mean": mean("objective"),
        "objective_std": std("objective"),
        "return_mean": mean("return"),
        "dis_cost_mean": mean("dis_cost"),
        "tasks_done_mean": mean("tasks_done"),
        "robots_used_mean": mean("robots_used"),
        "latency_p50_s": lat[len(lat) // 2],
        "latency_max_s": lat[-1],
        "rows": rows,
    }


def evaluate_dynamic(policy: ThreeLayerPolicy, instances: Sequence[Instance], *, seed: int = 0) -> dict:
    """Simulator episodes (greedy policy): means of return, distance cost, tasks done, and the
    per-round decision latency (p50 / max over all rounds)."""
    from mrta_opt.dynamic.simulator import simulate

    recs = [simulate(inst, policy, seed=seed) for inst in instances]
    lat = sorted(x for r in recs for x in r.latencies)
    rows = [
        {
            "instance": r.instance,
            "objective": r.return_,
            "return": r.reward - r.activation_cost,
            "dis_cost": r.distance_cost,
            "tasks_done": r.tasks_completed,
            "tasks": r.tasks_total,
            "robots_used": r.robots_deployed,
            "rounds": r.rounds,
        }
        for r in recs
    ]
    mean = lambda key: statistics.fmean(r[key] for r in rows)  # noqa: E731
    return {
        "mode": "greedy",
        "instances": len(rows),
        "objective_mean": mean("objective"),
        "objective_std": statistics.pstdev(r["objective"] for r in rows),
        "return_mean": mean("return"),
        "dis_cost_mean": mean("dis_cost"),
        "tasks_done_mean": mean("tasks_done"),
        "robots_used_mean": mean("robots_used"),
        "rounds_mean": mean("rounds"),
        "latency_p50_s": lat[len(lat) // 2] if lat else None,
        "latency_max_s": lat[-1] if lat else None,
        "rows": rows,
    }


def main(argv: list[str] | None = None) -> int:
    from learned.three_layer.plugin import load_policy

    ap = argparse.ArgumentParser(prog="python -m learned.three_layer.evaluate", description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--family", default="paper-static")
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--sequencer", default="auto", choices=("auto", "pointer", "insertion"))
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("-o", "--output", default=None, help="also write the JSON here")
    ap.add_argument("--dynamic", action="store_true", help="simulator episodes (greedy) instead of static rounds")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    policy = load_policy(args.checkpoint, sequencer=args.sequencer)
    insts = [generate(args.family, seed=s) for s in parse_seeds(args.seeds)]
    out = {
        "checkpoint": args.checkpoint,
        "family": args.family,
        "seeds": args.seeds,
        "sequencer": type(policy.sequencer).__name__,
    }
    if args.dynamic:
        out["greedy"] = evaluate_dynamic(policy, insts)
    else:
        for mode in ("greedy", "sample"):
            out[mode] = evaluate_static(policy, insts, mode=mode, n_samples=args.samples)
    text = json.dumps(out, indent=1) + "\n"
    if args.output:
        write_atomic(args.output, text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
