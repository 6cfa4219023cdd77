"""Gap of the sequence layer against exact open-path optima (Held–Karp).

    python -m learned.three_layer.sequence.evaluate --checkpoint learned/checkpoints/sequence.pt \
        --sizes 5,10,15,20 --instances 200 --out reports/learned/sequence_eval.md

Instances: robot start and n tasks uniform on the map (the training distribution), drawn
from ``np.random.default_rng([seed, n])`` so every size has its own fixed set. Optima are
cached (``--cache``) because n = 20 costs seconds per instance. Gap = length / optimum − 1,
averaged over instances. Baselines: random order, nearest neighbour, nearest neighbour +
2-opt, and cheapest insertion + 2-opt (:class:`learned.three_layer.sequencing.InsertionSequencer`, the
three-layer policy's fallback when no pointer checkpoint exists). The policy rows: greedy
decoding; best of ``--samples`` sampled orders plus the greedy one (what
``SequencePolicy.order(mode="sample")`` returns); greedy followed by 2-opt.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from learned.three_layer.sequence.held_karp import held_karp, path_length
from mrta_opt.errors import InputError
from mrta_opt.io import write_atomic
from mrta_opt.routes.distance import point_path
from mrta_opt.routes.two_opt import two_opt as routes_two_opt


def instances(n: int, count: int, seed: int, map_size: float = 20.0):
    """start: ``[count, 2]``, tasks: ``[count, n, 2]`` in map units."""
    rng = np.random.default_rng([seed, n])
    return rng.random((count, 2)) * map_size, rng.random((count, n, 2)) * map_size


def nearest_neighbour(start, task) -> list[int]:
    left, pos, order = list(range(len(task))), np.asarray(start, float), []
    while left:
        d = np.linalg.norm(task[left] - pos, axis=1)
        pos = task[left[int(np.argmin(d))]]
        order.append(left.pop(int(np.argmin(d))))
    return order


def two_opt(start, task, order, closed: bool = False) -> list[int]:
    """First-improvement 2-opt on the path start → order (→ start), start fixed
    (:func:`mrta_opt.routes.two_opt.two_opt`)."""
    d, s, e = point_path(task, start, start if closed else None)
    return routes_two_opt(d, s, e, list(order))


def optima(n: int, count: int, seed: int, closed: bool, cache: Path | None, map_size: float = 20.0):
    starts, tasks = instances(n, count, seed, map_size)
    path = None if cache is None else cache / f"hk_n{n}_i{count}_s{seed}_{'closed' if closed else 'open'}.npz"
    if path is not None and path.is_file():
        data = np.load(path)
        if np.array_equal(data["starts"], starts) and np.array_equal(data["tasks"], tasks):
            return starts, tasks, data["opt"]
    opt = np.array([held_karp(s, t, closed)[0] for s, t in zip(starts, tasks)])
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, starts=starts, tasks=tasks, opt=opt)
        tmp.replace(path)
    return starts, tasks, opt


def policy_rows(policy, starts, tasks, samples: int, seed: int, closed: bool):
    """Per-instance lengths of greedy, best-of-``samples`` and greedy + 2-opt, and the median
    greedy latency (ms per call, one thread)."""
    import torch

    torch.set_num_threads(1)
    greedy, best, polished, ms = [], [], [], []
    for k, (s, t) in enumerate(zip(starts, tasks)):
        t0 = time.perf_counter()
        g = policy.order(s, t, mode="greedy")
        ms.append((time.perf_counter() - t0) * 1e3)
        b = policy.order(s, t, mode="sample", n_samples=samples, seed=seed * 1_000_003 + k)
        for o in (g, b):
            if sorted(o) != list(range(len(t))):
                raise AssertionError(f"policy returned a non-permutation {o}")
        greedy.append(policy.length(s, t, g))
        best.append(policy.length(s, t, b))
        polished.append(path_length(s, t, two_opt(s, t, g, closed), closed))
    return np.array(greedy), np.array(best), np.array(polished), float(np.median(ms))


def evaluate(
    checkpoint: str | Path | None,
    sizes: list[int],
    count: int,
    seed: int = 2024,
    samples: int = 16,
    cache: Path | None = None,
    closed: bool | None = None,
) -> list[dict]:
    """One row per size: mean lengths and mean gaps (fractions) of every method."""
    policy = None
    if checkpoint is not None:
        from learned.three_layer.sequence.pointer import SequencePolicy

        policy = SequencePolicy.load(checkpoint)
        closed = policy.return_to_start if closed is None else closed
        if closed != policy.return_to_start:
            raise InputError("closed", "differs from the checkpoint's return_to_start")
    closed = bool(closed)
    rows = []
    for n in sizes:
        t0 = time.perf_counter()
        starts, tasks, opt = optima(n, count, seed, closed, cache)
        hk_s = time.perf_counter() - t0
        rng = np.random.default_rng([seed, n, 1])
        methods = {
            "random": [path_length(s, t, rng.permutation(n), closed) for s, t in zip(starts, tasks)],
            "nearest neighbour": [path_length(s, t, nearest_neighbour(s, t), closed) for s, t in zip(starts, tasks)],
            "NN + 2-opt": [
                path_length(s, t, two_opt(s, t, nearest_neighbour(s, t), closed), closed) for s, t in zip(starts, tasks)
            ],
        }
        if not closed:  # the three-layer policy's fallback sequencer (open paths only)
            from learned.three_layer.sequencing import InsertionSequencer

            ins = InsertionSequencer()
            methods["insertion + 2-opt"] = [path_length(s, t, ins.order(s, t), closed) for s, t in zip(starts, tasks)]
        row = {"n": n, "instances": count, "closed": closed, "opt": float(opt.mean()), "hk_s": hk_s}
        if policy is not None:
            g, b, p, ms = policy_rows(policy, starts, tasks, samples, seed, closed)
            methods["pointer greedy"] = g
            methods[f"pointer best-of-{samples}"] = b
            methods["pointer greedy + 2-opt"] = p
            row["greedy_ms"] = ms
        for name, lengths in methods.items():
            gaps = np.asarray(lengths) / opt - 1
            if (gaps < -1e-9).any():
                raise AssertionError(f"{name} beat the Held–Karp optimum at n={n}: bug")
            row[name] = float(gaps.mean())
            row[name + " optimal"] = float((gaps < 1e-6).mean())
        rows.append(row)
    return rows


def markdown(rows: list[dict], command: str) -> str:
    closed = rows[0]["closed"]
    methods = [
        k
        for k in rows[0]
        if k not in ("n", "instances", "closed", "opt", "hk_s", "greedy_ms") and not k.endswith(" optimal")
    ]
    lines = [
        f"Mean gap to the Held–Karp optimum ({'closed' if closed else 'open'} path from the "
        "robot start), length / optimum − 1; in brackets the share of instances solved to "
        "optimality.",
        "",
        f"Command: `{command}`",
        "",
        "| n | instances | mean optimum | " + " | ".join(methods) + " | greedy ms/call |",
        "|---:|---:|---:|" + "---:|" * len(methods) + "---:|",
    ]
    for r in rows:
        cells = [f"{100 * r[m]:.2f} % ({100 * r[m + ' optimal']:.0f} %)" for m in methods]
        lines.append(
            f"| {r['n']} | {r['instances']} | {r['opt']:.3f} | "
            + " | ".join(cells)
            + f" | {r.get('greedy_ms', float('nan')):.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m learned.three_layer.sequence.evaluate", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--checkpoint",
        default="learned/checkpoints/sequence.pt",
        help="policy file; 'none' evaluates the baselines only",
    )
    parser.add_argument("--sizes", default="5,10,15,20")
    parser.add_argument("--instances", type=int, default=200)
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--cache", default="runs/sequence/hk_cache")
    parser.add_argument("--out", default=None, help="write the markdown table here")
    args = parser.parse_args(argv)
    try:
        sizes = [int(s) for s in args.sizes.split(",") if s]
    except ValueError:
        raise InputError("--sizes", f"expected comma-separated integers, got {args.sizes!r}") from None
    ckpt = None if args.checkpoint == "none" else args.checkpoint
    rows = evaluate(ckpt, sizes, args.instances, args.seed, args.samples, Path(args.cache))
    command = "python -m learned.three_layer.sequence.evaluate " + " ".join(sys.argv[1:] if argv is None else argv)
    text = markdown(rows, command)
    if args.out:
        write_atomic(args.out, text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
