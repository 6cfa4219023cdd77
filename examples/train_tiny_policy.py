"""Train the three-layer RL policy for a few episodes, then solve with the checkpoint.
Needs the learned extra (torch): pip install -c constraints.txt -e '.[learned]'.

    python examples/train_tiny_policy.py --out /tmp/train             # 40 episodes on small instances
    python examples/train_tiny_policy.py --tiny --out /tmp/train      # 4 episodes (the test)

The real runs use the committed configs:
mrta train --config learned/configs/three_layer/paper-static.toml -o runs/static.
Writes the config, the run folder (checkpoint.pt, metrics.csv, curve.png) and a solution under --out.
"""

import argparse
import os
import tempfile
from pathlib import Path

import torch

from learned.three_layer.config import TrainConfig
from learned.three_layer.train import train
from mrta_opt import evaluate, solve
from mrta_opt.generate import generate

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--out", help="folder for the run and its solution (default: a new temporary folder)")
parser.add_argument(
    "--tiny",
    action="store_true",
    default=bool(os.environ.get("MRTA_EXAMPLES_TINY")),
    help="tiny budget (also: MRTA_EXAMPLES_TINY=1)",
)
args = parser.parse_args()
out = Path(args.out or tempfile.mkdtemp(prefix="mrta-train-"))
out.mkdir(parents=True, exist_ok=True)
torch.set_num_threads(1)  # small networks: one thread is faster (and reproducible)

# 1. A config: the paper's static setting (Table 1 values are TrainConfig's defaults) on small
#    instances with small networks and buffers. learned/configs/*.toml hold the real ones.
cfg = TrainConfig.from_dict(
    {
        "env": "static",
        "family": "paper-static",
        "n_tasks": [8, 10],
        "n_robots": [3, 4],
        "k": 3,
        "hidden": 16,
        "batch_size": 4,
        "buffer_size": 20,
        "selection_buffer_size": 200,
        "episodes": 4 if args.tiny else 40,
        "updates_per_episode": 2,
        "envs_per_step": 2,
        "eval_every": 4 if args.tiny else 20,
        "eval_instances": 1,
        "checkpoint_every": 4 if args.tiny else 20,
        "seed": 0,
    },
    source="train_tiny_policy.py",
)
run = out / "run"

# 2. Train: checkpoint.pt, resume.pt (continue with resume=True), metrics.csv, eval.csv, curve.png.
result = train(cfg, run, progress=False, command="examples/train_tiny_policy.py")
print(f"trained {result['episodes']} episodes in {result['wall_s']:.1f}s -> {run / 'checkpoint.pt'}")

# 3. Solve with it: the "three-layer" solver takes any checkpoint through params.checkpoint.
inst = generate("paper-static", n=10, m=4, k=3, seed=100)  # a seed the training never drew from
learned, _ = solve("three-layer", inst, time_limit=5.0, seed=0, params={"checkpoint": str(run / "checkpoint.pt")})
greedy, _ = solve("greedy", inst, time_limit=5.0, seed=0)
learned.dump(out / "three-layer.json")
for name, sol in (("three-layer", learned), ("greedy", greedy)):
    ev = evaluate(inst, sol.routes)
    print(f"{name:12} objective {ev.objective:8.3f}  tasks {ev.tasks_served}/{inst.n}  feasible {ev.feasible}")
print("(a few episodes teach little: the committed checkpoints trained for 1000)")
