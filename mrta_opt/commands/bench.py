"""``mrta bench``: run every (instance, solver, seed) job into a SQLite results store (resumable)."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any, Callable, Sequence

from mrta_opt import fields
from mrta_opt.commands import options
from mrta_opt.errors import InputError
from mrta_opt.io import loads

if TYPE_CHECKING:
    from mrta_opt.bench.jobs import Job

EXAMPLES = """examples:
  mrta bench --instances instances/tiny --solvers greedy,ortools --n-seeds 3 --time-limit 2 --db r.sqlite
  mrta bench --instances instances/small --solvers all --time-limit 5 --check -o reports/small
  mrta bench --instances instances/small --solvers ga --params '{"ga": {"population": 100}}' --seeds 0-4
  mrta bench --instances instances/paper-dynamic --policies auction,rolling:greedy --time-limit 1

Every (instance, solver, params, seed, time limit) job is stored once: rerunning the same
command runs only the jobs without a row (resume after Ctrl-C), and reruns the rows made by
other code or with another checkpoint (--keep-stale keeps them). Before the sweep it prints the
job count and a worst-case time; off a terminal, a progress line every ~30 s."""


def register(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="run solvers (or dynamic policies) on instance sets into a results DB",
        description="Run every (instance, solver, seed) job into a SQLite results store "
        "(resumable), then print a summary and every distinct error.",
        epilog=EXAMPLES,
    )
    p.add_argument(
        "--instances",
        nargs="+",
        required=True,
        metavar="PATH",
        help="instance folders (manifest.json or *.json) and/or files",
    )
    p.add_argument(
        "--solvers",
        default=None,
        help="comma-separated registered solver names (or module:Class of an unregistered "
        "solver), or 'all' (every available registered one)",
    )
    p.add_argument(
        "--policies", default=None, help="dynamic runs: comma-separated policies (e.g. rolling:greedy,auction)"
    )
    options.add_seeds(p, default="0", legacy_list=True)
    p.set_defaults(_seeds_note=True)  # --seeds N meant 0..N-1 here before it meant seed N
    p.add_argument(
        "--time-limit", type=float, default=5.0, help="seconds per solve (dynamic episodes: per allocation round)"
    )
    p.add_argument(
        "--params",
        default=None,
        help='JSON object: solver name -> parameter overrides, e.g. {"ga": {"population": 100}} '
        "(fields: mrta solvers --params NAME)",
    )
    p.add_argument("--db", default="results.sqlite", help="results store")
    p.add_argument(
        "--executor",
        default="local",
        choices=("local", "ray", "inline"),
        help="local process pool, a Ray cluster, or this process",
    )
    p.add_argument("--workers", type=int, default=None, help="parallel jobs (default: CPU count)")
    p.add_argument("--address", default=None, help="Ray cluster address to join (with --executor ray)")
    p.add_argument("--retry-errors", action="store_true", help="rerun jobs whose solver raised")
    p.add_argument(
        "--keep-stale",
        action="store_true",
        help="reuse stored rows made by other code (another commit of mrta_opt/learned) or with "
        "another checkpoint instead of rerunning them (the default reruns them)",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="exit 1 on a solver error, an infeasible plan, exact solvers disagreeing, or a run "
        "beating a proven optimum",
    )
    p.add_argument(
        "-o",
        "--out",
        "--report",
        dest="report",
        default=None,
        metavar="DIR",
        help="also write the report (as mrta report --out DIR) to DIR",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar or progress lines")
    p.set_defaults(func=run)


def parse_params(text: str | None) -> dict:
    if not text:
        return {}
    params = loads(text, source="--params")
    if not isinstance(params, dict) or not all(isinstance(v, dict) for v in params.values()):
        raise InputError("--params", "expected a JSON object of solver name -> object of overrides")
    return params


def parse_seeds(args) -> list[int]:
    import re

    from mrta_opt.bench.jobs import check_seeds

    for flag, text in (("--seeds", args.seeds), ("--seed-list", getattr(args, "seed_list", None))):
        # before parsing: a seed past the store's integer is refused, not expanded or noted
        check_seeds([int(t) for t in re.findall(r"\d+", text or "")], flag)
    seeds = options.seeds(args, prog="mrta bench")
    check_seeds(seeds)
    return seeds


def check_params(params: dict, solvers: list, policies: list[str]) -> None:
    """Every --params entry names a solver or policy of this run, and a solver's overrides
    build its params dataclass: caught here rather than as one stored error per job."""
    from mrta_opt.solvers import registry
    from mrta_opt.solvers.base import make_params

    by_name = {s if isinstance(s, str) else s.name: s for s in solvers}
    for name, overrides in params.items():
        if name in policies:
            continue  # make_episode_jobs builds each policy once with its overrides
        if name not in by_name:
            raise InputError("--params", f"{name!r} is not among --solvers/--policies")
        s = by_name[name]
        solver = registry.get(s) if isinstance(s, str) else s
        try:
            make_params(solver.params_type, overrides)
        except InputError as exc:
            raise InputError(
                f"params.{name}" + (exc.field[len("params") :] if exc.field.startswith("params") else ""), exc.problem
            ) from None


def resolve_solvers(spec: str) -> list:
    from mrta_opt.bench.runner import available_solvers
    from mrta_opt.solvers import registry

    if spec.strip() == "all":
        names = available_solvers()
        if not names:
            raise InputError("--solvers", "no registered solver is available here")
        for name in registry.names():
            if name not in names:
                try:
                    registry.get(name)
                except InputError as exc:
                    print(f"mrta bench: --solvers all skips {exc.problem}", file=sys.stderr)
        return names
    names = [s.strip() for s in spec.split(",") if s.strip()]
    if not names:
        raise InputError("--solvers", "expected at least one solver name")
    out = []
    for nm in names:
        if ":" in nm:  # an unregistered solver class, module:Class (importable by the workers too)
            out.append(_solver_object(nm))
        else:
            registry.get(nm)  # unknown or unavailable names fail now, not in every worker
            out.append(nm)
    return out


def _solver_object(target: str):
    import importlib

    module, _, attr = target.partition(":")
    try:
        cls = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise InputError("--solvers", f"cannot load {target!r}: {exc}") from None
    try:
        solver = cls()
    except TypeError as exc:  # not a class, or one that needs arguments
        raise InputError("--solvers", f"{target!r} is not a solver class ({exc})") from None
    if not (
        isinstance(getattr(solver, "name", None), str)
        and callable(getattr(solver, "solve", None))
        and callable(getattr(solver, "supports", None))
    ):
        raise InputError("--solvers", f"{target!r} is not a solver (needs name, supports() and solve())")
    return solver


def run(args) -> int:
    from mrta_opt.bench import jobs as jobs_mod
    from mrta_opt.bench.failures import error_groups, stored_errors
    from mrta_opt.bench.progress import Heartbeat, plan_line
    from mrta_opt.bench.runner import progress_enabled
    from mrta_opt.bench.store import Store
    from mrta_opt.bench.sweep import run_bench

    fields.time_limit(args.time_limit, "--time-limit")
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", f"expected at least 1, got {args.workers}")
    if not args.solvers and not args.policies:
        raise InputError("--solvers", "give --solvers and/or --policies")
    seeds = parse_seeds(args)
    params = parse_params(args.params)
    refs = jobs_mod.load_instances(args.instances)
    solvers = resolve_solvers(args.solvers) if args.solvers else []
    policies = [p.strip() for p in args.policies.split(",") if p.strip()] if args.policies else []
    check_params(params, solvers, policies)
    if args.report:  # a report folder that would swallow the store is refused before the sweep
        from mrta_opt.bench.report import check_report_dir

        check_report_dir(args.report, args.db)
    keys: set[tuple] = set()

    def start(todo: Sequence[Job], store: Store, executor: Any) -> Callable[[str, Job], None] | None:
        # the plan line before the sweep; the heartbeat during it
        keys.update(j.key for j in todo)
        stale_keys: set[tuple] = set()
        if not args.keep_stale:  # rows made by other code are about to be rerun: not "stored"
            from mrta_opt.bench.runner import job_provenance, stale_rows

            stale_keys = {k for ks in stale_rows(todo, store, job_provenance(todo))[0].values() for k in ks}
        stored = len((keys & store.existing_keys()) - stale_keys)
        dynamic = len({j.key for j in todo if j.kind == "dynamic"} - (store.existing_keys() - stale_keys))
        plan = plan_line(
            total=len(keys),
            stored=stored,
            time_limit=args.time_limit,
            workers=getattr(executor, "workers", 1),
            dynamic=dynamic,
        )
        print(f"mrta bench: {plan}", file=sys.stderr)
        return None if args.quiet or progress_enabled() else Heartbeat(len(keys) - stored)

    summary = run_bench(
        refs,
        solvers,
        policies=policies,
        seeds=seeds,
        time_limit=args.time_limit,
        db=args.db,
        params=params,
        workers=args.workers,
        executor=args.executor,
        address=args.address,
        progress=False if args.quiet else None,
        retry_errors=args.retry_errors,
        keep_stale=args.keep_stale,
        on_start=start,
    )
    with Store(args.db) as store:
        for note in summary.notes():
            print(f"mrta bench: {note}", file=sys.stderr)
        print(f"mrta bench: {summary.line()} -> {args.db}")
        for line in summary.integrity[:20]:
            print(f"  integrity: {line}", file=sys.stderr)
        # every distinct error of this command's jobs, run now or stored by an earlier run
        groups = error_groups(stored_errors(store, keys))
        if groups:
            runs = sum(len(g.instances) for g in groups)
            print(
                f"mrta bench: {runs} job{'s' * (runs != 1)} raised an error ({len(groups)} distinct; full "
                f"tracebacks in the store's runs.error; --retry-errors reruns them):",
                file=sys.stderr,
            )
            for g in groups[:20]:
                print(f"  error: {g.line()}", file=sys.stderr)
            if len(groups) > 20:
                print(f"  ... and {len(groups) - 20} more", file=sys.stderr)
        refusals = error_groups(stored_errors(store, keys, status="refused"), "refused")
        if refusals:
            runs = sum(len(g.instances) for g in refusals)
            print(
                f"mrta bench: {runs} job{'s' * (runs != 1)} refused by the solver ({len(refusals)} distinct "
                "reason(s); a refusal is not a failure):",
                file=sys.stderr,
            )
            for g in refusals[:20]:
                print(f"  refused: {g.line()}", file=sys.stderr)
            if len(refusals) > 20:
                print(f"  ... and {len(refusals) - 20} more", file=sys.stderr)
        code = 0
        if args.check:
            from mrta_opt.bench.gaps import integrity_failures

            failures = integrity_failures(store)
            for f in failures:
                print(f"  CHECK FAILED: {f}", file=sys.stderr)
            if groups:
                print(f"  CHECK FAILED: {len(groups)} distinct solver error(s), listed above", file=sys.stderr)
            code = 1 if failures or groups else 0
    if args.report:
        from mrta_opt.bench.report import write_report

        out = write_report(args.db, args.report)
        print(f"mrta bench: report -> {out}")
    return code
