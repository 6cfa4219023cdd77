"""``mrta simulate``: run one dynamic episode of a policy on a scenario and write its record."""

from __future__ import annotations

from pathlib import Path

from mrta_opt.errors import InputError
from mrta_opt.io import loads, refuse_overwrite


EXAMPLES = """examples:
  mrta simulate instances/paper-dynamic/paper-dynamic-n50-m15-k3-s0.json --policy auction -o record.json
  mrta simulate scenario.json --policy rolling:ortools:2 --time-limit 1 --bound
  mrta simulate scenario.json --replay record.json      # re-simulate a record and compare"""


def register(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="run a dynamic episode (robots and tasks arriving over time)",
        description="Run one dynamic episode (robots and tasks arriving over time, one allocation "
        "round per event) of a policy on a scenario, print its return, and write "
        "the mrta-episode/1 record.",
        epilog=EXAMPLES,
    )
    p.add_argument("scenario", help="mrta-instance/1 JSON file (arrival/release times, horizon, fleet limit)")
    p.add_argument(
        "--policy",
        default="auction",
        help="rolling:SOLVER (re-solve each round with a registered solver; rolling:SOLVER:K "
        "hands out only the first K tasks of each route) or a named online policy: "
        "auction, nearest, or a plugin",
    )
    p.add_argument("--time-limit", type=float, default=1.0, help="seconds per round for rolling:SOLVER")
    p.add_argument("--params", default=None, help="JSON object of solver/policy parameter overrides")
    p.add_argument("--seed", type=int, default=0, help="the episode's seed (consumption noise, policies)")
    p.add_argument(
        "--noise-std", type=float, default=0.0, help="relative std of actual resource consumption (0: exact demands)"
    )
    p.add_argument(
        "--bound", action="store_true", help="also compute the static upper bound (arrival times ignored) and the gap"
    )
    p.add_argument(
        "-o",
        "--out",
        "--output",
        dest="output",
        default=None,
        metavar="PATH",
        help="write the episode record (mrta-episode/1 JSON) here",
    )
    p.add_argument(
        "--events-jsonl",
        action="store_true",
        help="write the event log as <record>.events.jsonl beside the record instead of inline",
    )
    p.add_argument(
        "--replay",
        default=None,
        metavar="RECORD",
        help="instead of simulating, re-simulate RECORD's logged allocations on the scenario "
        "and compare every event and total with the record: exit 0 when all match, "
        "1 on a mismatch (the first differing event and field is printed)",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from mrta_opt.dynamic.record import EpisodeRecord
    from mrta_opt.dynamic.replay import ReplayMismatch, replay_record

    from mrta_opt.commands.options import load_instance

    from mrta_opt.fields import time_limit

    time_limit(args.time_limit, "--time-limit")
    if args.output == "-":
        raise InputError("--out", "an episode record goes to a file (its summary is what stdout shows); give a path")
    inst = load_instance(args.scenario, what="scenario")
    inputs = {"scenario": args.scenario, "--replay record": args.replay}
    refuse_overwrite(args.output, inputs)
    if args.output and args.events_jsonl:  # the event log goes beside the record
        out = Path(args.output)
        refuse_overwrite(out.with_name(out.stem + ".events.jsonl"), inputs, "--events-jsonl")
    if args.replay:
        rec = EpisodeRecord.load(args.replay)
        try:
            res = replay_record(inst, rec)
        except ReplayMismatch as exc:
            print(f"replayed {len(rec.events)} events: MISMATCH at {exc}")
            return 1
        print(
            f"replayed {len(rec.events)} events: every event and total matches the re-simulation; "
            f"return {res.return_:.6g}, tasks {res.tasks_completed}, robots {res.robots_deployed}"
        )
        return 0
    from dataclasses import replace

    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.simulator import simulate

    params = loads(args.params, source="--params") if args.params else None
    if params is not None and not isinstance(params, dict):
        raise InputError("--params", "expected a JSON object")
    policy = make_policy(args.policy, time_limit=args.time_limit, params=params)
    record = simulate(inst, policy, seed=args.seed, noise_std=args.noise_std, policy_name=args.policy)
    if args.bound:
        from mrta_opt.dynamic.bound import upper_bound

        b = upper_bound(inst, time_limit=max(10.0, args.time_limit), seed=args.seed)
        record = replace(record, bound=b.value)
        gap = (b.value - record.return_) / max(abs(b.value), 1e-9)
        print(f"upper bound {b.value:.6g} ({b.kind}, {b.source}); gap {100 * gap:.2f}%")
    print(record.summary())
    if args.output:
        record.dump(args.output, jsonl=args.events_jsonl)
        print(f"record -> {Path(args.output)}")
    return 0
