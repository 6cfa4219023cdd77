"""Simulator throughput, one checkout against another, run in turns on the same machine.

``bench_simulator.py`` (pytest-benchmark) times this checkout; this script puts figures for
several checkouts side by side, each measured in its own process, the processes taking turns
(old, new, old, new, ...) so that the load of a shared machine falls on both alike::

    git worktree add /tmp/old-sim 7e39353
    .venv/bin/python benchmarks/simulator_speed.py --checkout before=/tmp/old-sim --checkout after=. \\
        --out reports/simulator/bench_simulator.json

The scenario and the episodes are ``bench_simulator.py``'s: 200 tasks released over t in
[0, 100], 40 robots arriving in batches, seed 0, the ``nearest`` policy with 1 and 5 tasks per
robot. An *event* is one entry of the episode's event log (``EpisodeRecord.events``: rounds,
releases, arrivals, assignments, departures, completions, ...), as in ``bench_simulator.py``;
events/s = events / the episode's time. Per checkout and policy: ``whole`` (episodes with
the policy deciding: the benchmark's figure) and ``replay`` (the policy's recorded answers
replayed: the simulator alone), each as wall-clock and as process CPU time (the CPU figure
moves less with the machine's load), median and best over the episodes of every turn. The
machine's load average is recorded before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def worker(episodes: int) -> dict:
    """Time this process's ``mrta_opt`` (whichever PYTHONPATH gives) on the benchmark's episodes."""
    sys.path.insert(0, str(HERE))
    import mrta_opt
    from bench_simulator import Replay, scenario
    from mrta_opt.dynamic.policies import NearestPolicy
    from mrta_opt.dynamic.simulator import simulate

    inst, out = scenario(), {"package": str(Path(mrta_opt.__file__).parent)}
    for k in (1, 5):
        policy, answers = NearestPolicy(tasks_per_robot=k), []

        class Recorder:
            name = "nearest"

            def allocate(self, snapshot, policy=policy, answers=answers):
                answers.append(policy.allocate(snapshot))
                return answers[-1]

        simulate(inst, Recorder(), seed=0)
        for kind, make in (
            ("whole", lambda policy=policy: policy),
            ("replay", lambda answers=answers: Replay(answers)),
        ):
            wall, cpu, share = [], [], []
            for _ in range(episodes):
                p = make()
                t0, c0 = time.perf_counter(), time.process_time()
                rec = simulate(inst, p, seed=0)
                cpu.append(time.process_time() - c0)
                wall.append(time.perf_counter() - t0)
                share.append(sum(rec.latencies) / wall[-1])
            out[f"nearest-{k}/{kind}"] = {
                "events": len(rec.events),
                "rounds": rec.rounds,
                "wall_s": wall,
                "cpu_s": cpu,
                "policy_share": share,
            }
    return out


def summary(runs: list[dict]) -> dict:
    """Per case: median and best events/s over all episodes of all turns."""
    out = {}
    for case in (c for c in runs[0] if c != "package"):
        events = runs[0][case]["events"]
        wall = [w for r in runs for w in r[case]["wall_s"]]
        cpu = [c for r in runs for c in r[case]["cpu_s"]]
        out[case] = {
            "events": events,
            "rounds": runs[0][case]["rounds"],
            "episodes": len(wall),
            "events_per_s_wall_median": round(events / statistics.median(wall)),
            "events_per_s_wall_best": round(events / min(wall)),
            "events_per_s_cpu_median": round(events / statistics.median(cpu)),
            "events_per_s_cpu_best": round(events / min(cpu)),
        }
        if case.endswith("/whole"):
            out[case]["policy_share_median"] = round(
                statistics.median(s for r in runs for s in r[case]["policy_share"]), 3
            )
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--checkout",
        action="append",
        metavar="LABEL=PATH",
        help="a checkout to time (its mrta_opt goes first on PYTHONPATH); default: this one",
    )
    ap.add_argument("--turns", type=int, default=4, help="turns per checkout (default 4)")
    ap.add_argument("--episodes", type=int, default=9, help="episodes per case and turn (default 9)")
    ap.add_argument("--out", type=Path, help="write the summary JSON here (atomically)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(args.episodes)))
        return 0
    checkouts = []
    for spec in args.checkout or [f"this={HERE.parent}"]:
        label, sep, path = spec.partition("=")
        if not sep or not label or not Path(path, "mrta_opt").is_dir():
            print(
                f"error: --checkout: expected LABEL=PATH to a checkout holding mrta_opt/, got {spec!r}", file=sys.stderr
            )
            return 2
        checkouts.append((label, str(Path(path).resolve())))
    load_before, runs = os.getloadavg(), {label: [] for label, _ in checkouts}
    for _ in range(args.turns):
        for label, path in checkouts:
            env = {**os.environ, "PYTHONPATH": path}
            done = subprocess.run(
                [sys.executable, __file__, "--worker", "--episodes", str(args.episodes)],
                env=env,
                cwd=path,
                check=True,
                capture_output=True,
                text=True,
            )
            runs[label].append(json.loads(done.stdout))
    result = {
        "benchmark": "benchmarks/simulator_speed.py (the scenario and policies of benchmarks/bench_simulator.py)",
        "event": "one entry of EpisodeRecord.events (round events included); events/s = events / episode time",
        "machine": {
            "cpus": os.cpu_count(),
            "python": sys.version.split()[0],
            "load_average_before": [round(x, 2) for x in load_before],
            "load_average_after": [round(x, 2) for x in os.getloadavg()],
        },
        "turns": args.turns,
        "episodes_per_turn": args.episodes,
        "checkouts": {
            label: {"path": path, "package": runs[label][0]["package"], **summary(runs[label])}
            for label, path in checkouts
        },
    }
    text = json.dumps(result, indent=1) + "\n"
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.out.with_name(args.out.name + ".tmp")
        tmp.write_text(text)
        tmp.replace(args.out)
    print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
