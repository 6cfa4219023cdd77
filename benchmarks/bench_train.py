"""Training throughput of the three-layer trainer (learned.three_layer.train): episodes per second on
``paper-static`` (Env A) and ``paper-dynamic`` (Env B), this tree against another checkout
(the trainer before batching, e.g. ``git worktree add /tmp/old 7e39353``) in the same
conditions: the runs alternate old/new, so the machine's load falls on both alike.

    .venv/bin/python benchmarks/bench_train.py --old /tmp/old -o reports/learned/bench_train.json

Each run trains ``--episodes`` episodes from the config in its own tree (no evaluation,
one checkpoint at the end) in a fresh process with one torch thread, and reports the
episodes/s over the whole run and in the steady state after ``--warmup`` episodes (the static
global critic starts updating only once its buffer holds a batch: 64 episodes), from the
``charts/wall_s`` column of its metrics.csv. ``uptime`` is recorded around every run.
Variants set config fields (``envs_per_step=8``, ``updates_per_episode=1``, ...) on top of the
config; the old tree gets none. ``--learn`` adds the learning check: each run's checkpoint
scored on held-out seeds by this tree's policy under both Global decodes ("argmax", the
paper's, and "pack"), so old and new are judged alike after the same number of episodes.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RUN = r"""
import csv, json, sys, tempfile, time
import torch
from learned.three_layer.config import TrainConfig
from learned.three_layer.train import train
cfg_path, episodes, warmup, over, keep = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), json.loads(sys.argv[4]), sys.argv[5]
cfg = TrainConfig.from_toml(cfg_path)
fields = {"episodes": episodes, "checkpoint_every": episodes, "eval_every": 0, "threads": 1, **over}
cfg = cfg.replace(**fields)
with tempfile.TemporaryDirectory() as tmp:
    d = keep or tmp
    t0 = time.perf_counter()
    res = train(cfg, d, progress=False)
    total = time.perf_counter() - t0
    with open(d + "/metrics.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
wall = [float(r["charts/wall_s"]) for r in rows]
# wall_s is stamped per step; the steady rate counts the episodes of the steps after warm-up
first = next(i for i, r in enumerate(rows) if int(r["episode"]) >= warmup)
start = wall[first - 1] if first > 0 else 0.0
out = {"episodes": episodes, "train_wall_s": round(wall[-1], 2), "process_wall_s": round(total, 2),
       "eps_per_s": round(episodes / wall[-1], 3),
       "steady_eps_per_s": round((episodes - first) / (wall[-1] - start), 3) if wall[-1] > start else None}
print("RESULT " + json.dumps(out))
"""


def uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, timeout=10).stdout.strip()
    except OSError:
        return ""


def held_out(checkpoint: Path, env: str, seeds: int) -> dict:
    """Greedy objective of a trained checkpoint on held-out seeds 0..seeds-1, scored by this
    tree's policy and evaluator under each Global decode (old checkpoints load as "pack")."""
    from mrta_opt.generate import generate
    from learned.three_layer.evaluate import evaluate_dynamic, evaluate_static
    from learned.three_layer.plugin import load_policy

    family = "paper-static" if env == "static" else "paper-dynamic"
    insts = [generate(family, seed=s) for s in range(seeds)]
    out = {}
    for decode in ("argmax", "pack"):
        pol = load_policy(checkpoint, sequencer="insertion", decode=decode)
        r = evaluate_static(pol, insts) if env == "static" else evaluate_dynamic(pol, insts)
        out[decode] = round(r["objective_mean"], 2)
    return out


def run_one(tree: Path, config: str, episodes: int, warmup: int, over: dict, keep: str, timeout: float) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1"}
    before = uptime()
    t0 = time.time()
    proc = subprocess.run(
        [sys.executable, "-c", RUN, config, str(episodes), str(warmup), json.dumps(over), keep],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT ")]
    if proc.returncode != 0 or not line:
        raise SystemExit(f"run in {tree} failed:\n{proc.stderr[-2000:]}")
    res = json.loads(line[-1][len("RESULT ") :])
    return {
        **res,
        "uptime_before": before,
        "uptime_after": uptime(),
        "started": time.strftime("%H:%M:%S", time.gmtime(t0)),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", required=True, help="checkout of the trainer to compare against")
    ap.add_argument("--old-tag", default="old", help="its label in the output (default: old)")
    ap.add_argument("--envs", default="static,dynamic")
    ap.add_argument("--episodes", type=int, default=160, help="static episodes per run (dynamic: a quarter)")
    ap.add_argument("--warmup", type=int, default=64)
    ap.add_argument(
        "--variants",
        default='{"E8": {"envs_per_step": 8}}',
        help="JSON {name: {config field: value}} run on this tree; 'base' (the config) always runs",
    )
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--learn", action="store_true", help="held-out greedy objective of each run's checkpoint")
    ap.add_argument("--seeds", type=int, default=10, help="held-out seeds for --learn")
    ap.add_argument("--timeout", type=float, default=3000)
    ap.add_argument("-o", "--output", default=None)
    args = ap.parse_args(argv)
    new, old = Path(__file__).resolve().parents[1], Path(args.old).resolve()
    variants = {"base": {}, **json.loads(args.variants)}
    configs = {
        "static": "learned/configs/three_layer/paper-static.toml",
        "dynamic": "learned/configs/three_layer/paper-dynamic.toml",
    }
    results: list[dict] = []
    for env in args.envs.split(","):
        episodes = args.episodes if env == "static" else max(8, args.episodes // 4)
        warmup = args.warmup if env == "static" else min(args.warmup, episodes // 4)
        for rep in range(args.repeats):
            plan = [(args.old_tag, old, {})] + [(f"new:{name}", new, over) for name, over in variants.items()]
            for tag, tree, over in plan:  # interleaved: old, new variants, old, ...
                keep = tempfile.mkdtemp(prefix="bench_train_") if args.learn else ""
                res = run_one(tree, configs[env], episodes, warmup, over, keep, args.timeout)
                if keep:
                    res["held_out_greedy_objective"] = held_out(Path(keep) / "checkpoint.pt", env, args.seeds)
                    shutil.rmtree(keep, ignore_errors=True)
                row = {
                    "env": env,
                    "code": tag,
                    "tree": str(tree),
                    "overrides": over,
                    "repeat": rep,
                    "warmup_episodes": warmup,
                    **res,
                }
                results.append(row)
                print(json.dumps(row), flush=True)
    if args.output and Path(args.output).is_file():  # keep an earlier call's runs of other envs or trees
        done = {(r["env"], r["code"]) for r in results}
        kept = [
            r
            for r in json.loads(Path(args.output).read_text(encoding="utf-8"))["runs"]
            if (r["env"], r["code"]) not in done
        ]
        results = kept + results
    out = {"machine": {"cpus": os.cpu_count(), "note": "shared machine; see uptime per run"}, "runs": results}
    text = json.dumps(out, indent=1) + "\n"
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
