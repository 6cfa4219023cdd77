"""Median wall time of one ``nco`` solve (``learned.nco.plugin.plan``: features, the torch
encoder on one thread, the decoder, the evaluator's pick) on ``instances/paper-static``
s0–s9 (n = 40, m = 8), greedy and ×8 (``--modes``: also ×8 with 8 starts, ×8 with 8 samples
each), with the committed checkpoint.

    .venv/bin/python benchmarks/nco_latency.py [--repeats 5] [--baseline main] [--modes greedy x8]

``--baseline REV`` also times the decoder of ``learned/nco/infer.py`` at git revision REV,
interleaved with the current one solve by solve in this process (so both see the same machine
load), and prints the ratio of the medians; it checks that both give the same plans.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

from mrta_opt.instance import Instance
from learned.nco import infer, plugin

ROOT = Path(__file__).resolve().parents[1]
MODES = {
    "greedy": plugin.NcoParams(),
    "x8": plugin.NcoParams(augment=8),
    "x8+starts8": plugin.NcoParams(augment=8, starts=8),
    "x8+samples8": plugin.NcoParams(augment=8, samples=8),
}
SWAPPED = ("decode", "encode_many", "first_logits")


def infer_at(rev: str):
    """``learned/nco/infer.py`` of git revision ``rev``, loaded as a module of its own."""
    src = subprocess.run(
        ["git", "show", f"{rev}:learned/nco/infer.py"], cwd=ROOT, check=True, capture_output=True, text=True
    ).stdout
    path = Path(tempfile.mkdtemp()) / "infer_baseline.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("learned.nco._infer_baseline", path)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def use(mod) -> None:
    for name in SWAPPED:
        setattr(infer, name, getattr(mod, name))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="passes over the 10 instances per mode")
    ap.add_argument("--baseline", help="git revision whose learned/nco/infer.py is timed beside this one")
    ap.add_argument("--modes", nargs="*", choices=list(MODES), default=["greedy", "x8"])
    args = ap.parse_args()
    torch.set_num_threads(1)
    insts = [Instance.load(p) for p in sorted((ROOT / "instances" / "paper-static").glob("paper-static-*.json"))]
    current = type("current", (), {name: getattr(infer, name) for name in SWAPPED})
    variants = {"current": current}
    if args.baseline:
        variants = {"baseline": infer_at(args.baseline), **variants}
    plugin.load("")
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}, {os.cpu_count()} CPUs")
    for mode in args.modes:
        params = MODES[mode]
        times: dict[str, list[float]] = {v: [] for v in variants}
        for v, mod in variants.items():  # warm-up (and compilation) outside the timing
            use(mod)
            plans = [plugin.plan(inst, params, seed=0)[0] for inst in insts]
            if v == "baseline":
                ref = plans
            elif args.baseline and plans != ref:
                print(f"{mode}: the plans differ from the baseline's")
                return 1
        for _ in range(args.repeats):
            for inst in insts:
                for v, mod in variants.items():
                    use(mod)
                    t = time.perf_counter()
                    plugin.plan(inst, params, seed=0)
                    times[v].append(time.perf_counter() - t)
        med = {v: 1e3 * statistics.median(ts) for v, ts in times.items()}
        line = ", ".join(f"{v} {m:.2f} ms" for v, m in med.items())
        if args.baseline:
            line += f", current / baseline = {med['current'] / med['baseline']:.3f}"
        print(f"{mode}: median per solve over {len(times['current'])} solves: {line}")
    use(current)
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
