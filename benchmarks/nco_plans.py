"""Regression guard of the ``nco`` decoder: every rollout's routes (not only the best plan) of
the committed checkpoint on committed instance sets, greedy, ×8, ×8 with 8 starts and seeded
sampling, plus the solver path (``mrta solve nco``: the decoder under a deadline). A change to
the decoder's speed must leave this file identical.

    .venv/bin/python benchmarks/nco_plans.py -o before.json
    .venv/bin/python benchmarks/nco_plans.py -o after.json --compare before.json

(about two minutes on the shared 2-core box; ``--sets paper-static`` for a quick look)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch

from mrta_opt.instance import Instance
from mrta_opt.solvers.run import solve
from learned.nco import infer, plugin

ROOT = Path(__file__).resolve().parents[1]
SETS = ("paper-static", "mid", "small", "tiny", "limited-robots", "cvrplib")
MODES = {
    "greedy": plugin.NcoParams(),
    "x8": plugin.NcoParams(augment=8),
    "x8+starts8": plugin.NcoParams(augment=8, starts=8),
    "samples16": plugin.NcoParams(samples=16),
    "x8+samples8": plugin.NcoParams(augment=8, samples=8),
}


def instances(sets: list[str]) -> list[Instance]:
    return [
        Instance.load(p)
        for s in sets
        for p in sorted((ROOT / "instances" / s).glob("*.json"))
        if p.name not in ("manifest.json", "best_known.json")
    ]


def record(inst: Instance) -> dict:
    out = {}
    real = infer.decode
    for mode, params in MODES.items():
        seen: list = []

        def spy(*a, seen=seen, **k):
            got = real(*a, **k)
            seen.extend(got)
            return got

        infer.decode = spy
        try:
            best, info = plugin.plan(inst, params, seed=3)
        finally:
            infer.decode = real
        out[mode] = {"best": best, "objective": info["policy_objective"], "rollouts": seen}
    sol, _ = solve("nco", inst, time_limit=60.0, seed=0)
    out["solver"] = {r: list(t) for r, t in sol.routes.items()}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", required=True)
    ap.add_argument("--compare", help="an earlier output: exit 1 unless every route is the same")
    ap.add_argument("--sets", nargs="*", default=list(SETS))
    args = ap.parse_args()
    torch.set_num_threads(1)
    plugin.load("")
    res = {inst.name: record(inst) for inst in instances(args.sets)}
    Path(args.out).write_text(json.dumps(res, indent=0, sort_keys=True))
    if not args.compare:
        return 0
    ref = json.loads(Path(args.compare).read_text())
    diff = [(name, mode) for name in ref if name in res for mode in ref[name] if ref[name][mode] != res[name].get(mode)]
    common = [name for name in ref if name in res]
    cells = sum(len(ref[name]) for name in common)
    rollouts = sum(len(ref[name][m]["rollouts"]) for name in common for m in MODES)
    print(f"{len(common)} instances, {cells} (instance, mode) cells, {rollouts} rollouts compared: {len(diff)} differ")
    for name, mode in diff:
        a, b = ref[name][mode], res[name].get(mode)
        if mode == "solver" or b is None:
            print(f"  differs: {name} {mode}")
            continue
        n_diff = sum(x != y for x, y in zip(a["rollouts"], b["rollouts"]))
        best = "the same" if a["objective"] == b["objective"] else f"{a['objective']} -> {b['objective']}"
        print(f"  differs: {name} {mode}: {n_diff}/{len(a['rollouts'])} rollouts; best objective {best}")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
