"""Calibrate the ``paper-table2`` / ``paper-table2-dynamic`` families to the paper's Table 2.

Only the scenario's knobs move; the baselines run with their §5.3 defaults (GA 1000
generations x 50, PSO 1000 iterations x 50, auction), each with a wall-clock limit far above
what they need, so every run finishes its iteration budget and the same seed gives the same
plan. "return" = rewards − activation costs and "dis cost" = distance cost, the reading that
makes Table 2 add up (total return = return − dis cost in every column).

Static search (Env A): a coordinate search over shape knobs — task count ``n``, robots ``m``,
supply, ``rich``, the reward scale ``rho`` and the activation scale ``alpha`` (both relative
to a unit distance cost, multiplying paper-static's reward 4–10 + 0.8/unit and activation
3–8), and the demand shape — first coarse on ``--seeds`` instances, then on a finer grid
around the coarse optimum on ``--final-seeds`` instances (the committed set's seeds). Every
solver here is invariant to multiplying all rewards and costs by one factor ``c`` (they
compare plans, and every plan's value scales by ``c``), so each point gets its best ``c`` in
closed form and the score is the largest relative error over the six figures (GA, PSO,
auction x return, dis cost) at that ``c``. The chosen point's knobs become reward /
activation / distance scales ``c·rho``, ``c·alpha``, ``c``.

Dynamic search (Env B): the online auction (``mrta_opt.dynamic.policies.AuctionPolicy``) in
the simulator, two figures, the same closed-form ``c``. It starts from Env A's ratios of
reward, activation and distance cost with paper-dynamic's arrivals and moves ``n``, ``m``,
supply, arrival interval and the active limit; only if that misses 5 % do the reward and
activation ratios join the knobs.

    .venv/bin/python scripts/calibrate_table2.py search --log reports/calibration/table2-search.jsonl
    .venv/bin/python scripts/calibrate_table2.py verify          # the committed defaults, seeds 0-9

Both print a table; ``search`` appends every evaluated point to ``--log`` (JSON Lines).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from mrta_opt.dynamic.policies import AuctionPolicy
from mrta_opt.dynamic.simulator import simulate
from mrta_opt.generate import FAMILIES, generate
from mrta_opt.solvers.run import solve

#: Table 2 of the paper: (return, dis cost).
STATIC_TARGET = {"ga": (412.4, 188.2), "pso": (427.0, 166.0), "auction": (399.0, 187.0)}
DYNAMIC_TARGET = {"auction": (722.0, 305.0)}
#: Far above any run's need: the iteration budgets, not the clock, end GA and PSO.
NO_LIMIT = 86400.0
BASE_REWARD = (4.0, 10.0, 0.8)
BASE_ACTIVATION = (3.0, 8.0)


def overrides(point: dict, scale: float = 1.0) -> dict:
    """Generator options of a search point, all rewards and costs multiplied by ``scale``."""
    rho, alpha = point["rho"] * scale, point["alpha"] * scale
    o = {k: v for k, v in point.items() if k not in ("n", "m", "rho", "alpha")}
    o.update(
        reward_low=round(BASE_REWARD[0] * rho, 4),
        reward_high=round(BASE_REWARD[1] * rho, 4),
        reward_per_unit=round(BASE_REWARD[2] * rho, 4),
        activation_low=round(BASE_ACTIVATION[0] * alpha, 4),
        activation_high=round(BASE_ACTIVATION[1] * alpha, 4),
        distance_cost=round(scale, 4),
    )
    return o


def collect_static(n: int, m: int, options: dict, seeds) -> dict:
    """Per instance (return, dis cost) of each baseline (instance seeds ``seeds``; solver seed 0)."""
    out = {s: [] for s in STATIC_TARGET}
    for seed in seeds:
        inst = generate("paper-table2", n=n, m=m, seed=seed, **options)
        for s in STATIC_TARGET:
            sol, _ = solve(s, inst, time_limit=NO_LIMIT, seed=0)
            out[s].append((sol.reward - sol.activation_cost, sol.distance_cost))
    return out


def collect_dynamic(n: int, m: int, options: dict, seeds) -> dict:
    """Per instance (return, dis cost) of the online auction (episode seed 0)."""
    vals = []
    for seed in seeds:
        inst = generate("paper-table2-dynamic", n=n, m=m, seed=seed, **options)
        rec = simulate(inst, AuctionPolicy(), seed=0)
        vals.append((rec.reward - rec.activation_cost, rec.distance_cost))
    return {"auction": vals}


def means(values: dict) -> dict:
    return {s: tuple(np.mean(v, axis=0).tolist()) for s, v in values.items()}


def run_static(n: int, m: int, options: dict, seeds) -> dict:
    """Mean (return, dis cost) per baseline over ``seeds``."""
    return means(collect_static(n, m, options, seeds))


def run_dynamic(n: int, m: int, options: dict, seeds) -> dict:
    return means(collect_dynamic(n, m, options, seeds))


def ratios(ours: dict, target: dict) -> list[float]:
    return [o / t for s in target for o, t in zip(ours[s], target[s])]


def best_scale(ours: dict, target: dict) -> tuple[float, float]:
    """The factor c minimising max |c·x/t − 1| and that maximum: c = 2 / (min + max)."""
    r = ratios(ours, target)
    if min(r) <= 0:
        return 1.0, float("inf")
    c = 2.0 / (min(r) + max(r))
    return c, max(abs(c * x - 1.0) for x in r)


def residual(ours: dict, target: dict, scale: float = 1.0) -> float:
    return max(abs(scale * x - 1.0) for x in ratios(ours, target))


def table(ours: dict, target: dict, spread: dict | None = None) -> str:
    """Markdown: Table 2's figure, ours (± std over instances when ``spread`` is given), error."""
    lines = ["| baseline | metric | Table 2 | ours | rel. error |", "|---|---|---|---|---|"]
    for s in target:
        for k, (name, o, t) in enumerate(zip(("return", "dis cost"), ours[s], target[s])):
            sd = "" if spread is None else f" ± {spread[s][k]:.1f}"
            lines.append(f"| {s} | {name} | {t:g} | {o:.1f}{sd} | {100 * (o / t - 1):+.1f} % |")
    return "\n".join(lines)


# ------------------------------------------------------------------------ search
STATIC_START = dict(n=40, m=8, supply=0.9, rich=2.5, rho=1.0, alpha=1.0, dominant_low=3, dominant_high=6, off_high=2)
STATIC_GRID = {
    "n": [20, 25, 30, 40, 50, 60],
    "m": [4, 6, 8, 10, 12],
    "supply": [0.5, 0.7, 0.9, 1.2, 1.6],
    "rho": [0.5, 0.75, 1.0, 1.5, 2.0, 3.0],
    "alpha": [0.25, 0.5, 1.0, 2.0, 4.0],
    "rich": [1.5, 2.5, 4.0],
    "off_high": [0, 1, 2, 3],
}


def fine_grid(p: dict) -> dict:
    """Neighbours of a coarse optimum: ±1–3 tasks and robots, ±10–25 % on the real knobs."""
    near = lambda v, fs: sorted({round(v * f, 4) for f in fs})  # noqa: E731
    return {
        "n": sorted({max(4, p["n"] + d) for d in (-4, -2, 2, 4)}),
        "m": sorted({max(2, p["m"] + d) for d in (-3, -2, -1, 1, 2, 3)}),
        "supply": near(p["supply"], (0.8, 0.9, 1.1, 1.25)),
        "rho": near(p["rho"], (0.8, 0.9, 1.1, 1.25)),
        "alpha": near(p["alpha"], (0.6, 0.8, 1.25, 1.6)),
        "rich": near(p["rich"], (0.8, 1.25)),
        "dominant_high": [v for v in (5, 7) if v >= p["dominant_low"]],
    }


#: Env B: paper-dynamic's arrivals; the reward, activation and distance ratios start at the
#: static result's (the overall scale is fitted in closed form, as for Env A).
DYNAMIC_START = dict(n=50, m=15, supply=1.3, interval=30.0, group_min=2, group_max=3, max_active=6)
DYNAMIC_GRID = {
    "n": [30, 40, 50, 60, 80, 100],
    "m": [10, 12, 15, 20, 25],
    "supply": [0.7, 0.9, 1.1, 1.3, 1.6, 2.0],
    "interval": [10.0, 20.0, 30.0, 45.0],
    "max_active": [4, 6, 8, 10],
}


class Log:
    def __init__(self, path: Path | None):
        self.path = path
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)

    def write(self, row: dict) -> None:
        print(json.dumps(row), flush=True)
        if self.path is not None:
            with open(self.path, "a") as f:
                f.write(json.dumps(row) + "\n")


def coordinate_search(evaluate, start: dict, grid: dict, deadline: float, passes: int = 3):
    """Cycle through the knobs, moving each to its best grid value with the others held;
    stop after ``passes`` passes, a pass that moves nothing, or the deadline."""
    best_point, best = dict(start), evaluate(start)
    for _ in range(passes):
        moved = False
        for knob, values in grid.items():
            for v in values:
                if time.monotonic() > deadline:
                    return best_point, best
                if v == best_point.get(knob):
                    continue
                cand = dict(best_point, **{knob: v})
                score = evaluate(cand)
                if score["residual"] < best["residual"] - 1e-9:
                    best_point, best, moved = cand, score, True
        if not moved:
            break
    return best_point, best


class Evaluator:
    """Scores search points (cached), logging each one."""

    def __init__(self, log: Log):
        self.log, self.cache = log, {}

    def static(self, point: dict, seeds: range, stage: str) -> dict:
        key = json.dumps([stage, point, list(seeds)], sort_keys=True)
        if key not in self.cache:
            t0 = time.perf_counter()
            ours = run_static(point["n"], point["m"], overrides(point), seeds)
            c, res = best_scale(ours, STATIC_TARGET)
            self.cache[key] = {
                "stage": stage,
                "seeds": len(seeds),
                "point": point,
                "scale": c,
                "residual": res,
                "ours_at_scale": {s: [c * x for x in v] for s, v in ours.items()},
                "seconds": round(time.perf_counter() - t0, 2),
            }
            self.log.write(self.cache[key])
        return self.cache[key]

    def dynamic(self, point: dict, seeds: range, stage: str) -> dict:
        key = json.dumps([stage, point, list(seeds)], sort_keys=True)
        if key not in self.cache:
            t0 = time.perf_counter()
            ours = run_dynamic(point["n"], point["m"], overrides(point), seeds)
            c, res = best_scale(ours, DYNAMIC_TARGET)
            self.cache[key] = {
                "stage": stage,
                "seeds": len(seeds),
                "point": point,
                "scale": c,
                "residual": res,
                "ours_at_scale": {s: [c * x for x in v] for s, v in ours.items()},
                "seconds": round(time.perf_counter() - t0, 2),
            }
            self.log.write(self.cache[key])
        return self.cache[key]


def search(args) -> None:
    log = Log(Path(args.log) if args.log else None)
    ev = Evaluator(log)
    t_end = time.monotonic() + 60 * args.minutes
    share = lambda f: time.monotonic() + f * max(0.0, t_end - time.monotonic())  # noqa: E731
    if args.static_point:
        point = json.loads(args.static_point)
    else:
        # 1. coarse, few seeds (or --coarse-point); 2. fine, on every committed seed
        if args.coarse_point:
            point = json.loads(args.coarse_point)
        else:
            point, _ = coordinate_search(
                lambda p: ev.static(p, range(args.seeds), "static-coarse"), STATIC_START, STATIC_GRID, share(0.35)
            )
        point, _ = coordinate_search(
            lambda p: ev.static(p, range(args.final_seeds), "static-fine"),
            point,
            fine_grid(point),
            share(0.75),
            passes=2,
        )
    score = ev.static(point, range(args.final_seeds), "static-fine")
    log.write({**score, "stage": "static-best"})

    # Env B: first with Env A's reward : activation : distance ratios (only the unit moves),
    # then, if that misses 10 %, with free ratios too
    base = {
        **{k: point[k] for k in ("rho", "alpha", "rich", "dominant_low", "dominant_high", "off_high")},
        **DYNAMIC_START,
    }
    dyn = lambda p: ev.dynamic(p, range(args.final_seeds), "dynamic")  # noqa: E731
    dpoint, dscore = coordinate_search(dyn, base, DYNAMIC_GRID, share(0.6))
    if dscore["residual"] > 0.05:
        grid = dict(
            DYNAMIC_GRID,
            rho=[round(point["rho"] * f, 4) for f in (0.8, 1.25, 1.6, 2.0, 2.5, 3.0)],
            alpha=[round(point["alpha"] * f, 4) for f in (0.5, 0.8, 1.25, 2.0)],
        )
        dpoint, dscore = coordinate_search(dyn, dpoint, grid, t_end)
    log.write({**dscore, "stage": "dynamic-best"})
    print("\nstatic:", json.dumps(point), "scale", round(score["scale"], 4))
    print("options:", json.dumps(overrides(point, score["scale"])))
    print(table(score["ours_at_scale"], STATIC_TARGET))
    print("\ndynamic:", json.dumps(dpoint), "scale", round(dscore["scale"], 4))
    print("options:", json.dumps(overrides(dpoint, dscore["scale"])))
    print(table(dscore["ours_at_scale"], DYNAMIC_TARGET))


def verify(args) -> None:
    """The committed families' defaults on seeds 0..seeds-1: the calibration table."""
    seeds = range(args.seeds)
    for family, collect, target in (
        ("paper-table2", collect_static, STATIC_TARGET),
        ("paper-table2-dynamic", collect_dynamic, DYNAMIC_TARGET),
    ):
        f = FAMILIES[family]
        values = collect(f.n, f.m, {}, seeds)
        ours = means(values)
        spread = {s: tuple(np.std(v, axis=0).tolist()) for s, v in values.items()}
        print(
            f"\n{family} (n {f.n}, m {f.m}), instance seeds 0-{args.seeds - 1}, solver seed 0: "
            f"largest relative error {100 * residual(ours, target):.1f} %"
        )
        print(table(ours, target, spread))
        total = {s: np.mean([r - d for r, d in v]) for s, v in values.items()}
        print("total return (return − dis cost): " + ", ".join(f"{s} {t:.1f}" for s, t in total.items()))


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("search")
    a.add_argument("--seeds", type=int, default=4, help="instances per coarse point (seeds 0..N-1)")
    a.add_argument("--final-seeds", type=int, default=10, help="instances per fine / dynamic point")
    a.add_argument("--minutes", type=float, default=30.0, help="wall-clock budget of the search")
    a.add_argument("--coarse-point", default=None, help="skip the coarse static search: this point (JSON)")
    a.add_argument("--static-point", default=None, help="skip the static search: this point (JSON)")
    a.add_argument("--log", default=None, help="append every point to this JSON Lines file")
    b = sub.add_parser("verify")
    b.add_argument("--seeds", type=int, default=10)
    args = p.parse_args(argv)
    search(args) if args.cmd == "search" else verify(args)


if __name__ == "__main__":
    main(sys.argv[1:])
