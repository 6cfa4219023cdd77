"""One dynamic episode (robots and tasks arriving over time) with rolling re-solve, its
record, a replay check and the gap to the static upper bound.

    python examples/simulate_episode.py --out /tmp/episode
    python examples/simulate_episode.py --tiny --out /tmp/episode   # 12 tasks, 4 robots (the test)

Writes the mrta-episode/1 record of each policy under --out.
"""

import argparse
import os
import tempfile
from pathlib import Path

from mrta_opt.dynamic.bound import upper_bound
from mrta_opt.dynamic.record import EpisodeRecord
from mrta_opt.dynamic.replay import replay_record
from mrta_opt.dynamic.registry import make_policy
from mrta_opt.dynamic.simulator import simulate
from mrta_opt.generate import generate

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--out", help="folder for the episode records (default: a new temporary folder)")
parser.add_argument(
    "--tiny",
    action="store_true",
    default=bool(os.environ.get("MRTA_EXAMPLES_TINY")),
    help="tiny budget (also: MRTA_EXAMPLES_TINY=1)",
)
args = parser.parse_args()
out = Path(args.out or tempfile.mkdtemp(prefix="mrta-episode-"))
out.mkdir(parents=True, exist_ok=True)

# 1. A scenario: the paper's Env B family (robots and tasks arrive over time, a fleet limit).
scenario = generate("paper-dynamic", n=12 if args.tiny else 50, m=4 if args.tiny else 15, k=3, seed=0)
scenario.dump(out / "scenario.json")
print(
    f"scenario {scenario.name}: {scenario.n} tasks and {scenario.m} robots arriving until "
    f"t = {max(scenario.arrival_time.max(), scenario.release_time.max()):.1f}"
)

# 2. Policies: rolling re-solve (at every event, re-solve the open tasks with a static solver and
#    hand out the routes; rolling:SOLVER:K commits only each route's first K tasks) against the
#    online auction. Greedy keeps the tiny run fast; try rolling:ortools:2 with --time-limit 1.
policies = {"rolling:greedy": 0.2, "rolling:greedy:1": 0.2, "auction": 0.2}
records = {}
for spec, per_round in policies.items():
    policy = make_policy(spec, time_limit=per_round)
    record = simulate(scenario, policy, seed=0, policy_name=spec)  # same seed, same episode
    records[spec] = record
    path = out / f"episode-{spec.replace(':', '_')}.json"
    record.dump(path)
    print(record.summary())

# 3. The record is self-checking: re-simulating its logged allocations reproduces every event.
best = max(records, key=lambda s: records[s].return_)
saved = EpisodeRecord.load(out / f"episode-{best.replace(':', '_')}.json")
replay_record(scenario, saved)  # raises ReplayMismatch on any difference
print(f"replayed {len(saved.events)} events of {best}: identical")

# 4. How far from the best possible? The static upper bound ignores arrival times.
bound = upper_bound(scenario, time_limit=2.0 if args.tiny else 10.0, seed=0)
for spec, rec in records.items():
    print(
        f"{spec:18} return {rec.return_:9.3f}  gap to the {bound.kind} bound {bound.value:.3f}: "
        f"{100 * (bound.value - rec.return_) / max(abs(bound.value), 1e-9):6.2f}%"
    )
