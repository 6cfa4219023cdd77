"""``mrta_opt.bench`` from Python: the jobs ``mrta bench`` would run, into the same resumable
results store, in one call::

    from mrta_opt import run_bench
    summary = run_bench(["instances/tiny"], ["greedy", "ortools"], seeds=range(3), time_limit=1, db="r.sqlite")
    print(summary.line())
"""

from __future__ import annotations

import os
from typing import Any, Callable, Iterable, Mapping, Sequence

from mrta_opt.bench.jobs import InstanceRef, Job, load_instances, make_jobs
from mrta_opt.bench.runner import RunSummary
from mrta_opt.bench.store import Store
from mrta_opt.errors import InputError
from mrta_opt.instance import Instance


def run_bench(
    instances: Iterable[str | os.PathLike | Instance | InstanceRef],
    solvers: Sequence[Any],
    *,
    seeds: Iterable[int] = (0,),
    time_limit: float = 5.0,
    db: str | os.PathLike = "results.sqlite",
    params: Mapping[str, Mapping[str, Any]] | None = None,
    workers: int | None = None,
    executor: str = "inline",
    progress: bool | None = False,
    policies: Sequence[str] = (),
    address: str | None = None,
    retry_errors: bool = False,
    keep_stale: bool = False,
    on_start: Callable[[Sequence[Job], Store, Any], Callable[[str, Job], None] | None] | None = None,
) -> RunSummary:
    """Run every (instance, solver, seed) job that ``db`` has no row for and store its row.

    ``instances``: folders (``manifest.json`` or ``*.json``), files, or :class:`Instance`
    objects (set name ``python``); ``solvers``: registered names or Solver objects;
    ``policies``: dynamic policies (one episode job per scenario, policy and seed);
    ``params``: solver or policy name -> overrides. ``executor``: ``"inline"`` (this process, the
    default: works in a pasted snippet or a notebook), ``"local"`` (a pool of ``workers``
    processes; they are spawned, so a script must call this under ``if __name__ ==
    "__main__":``) or ``"ray"`` (``address``: a cluster to join). ``retry_errors`` reruns the
    jobs whose solver raised; ``keep_stale`` reuses rows made by other code instead of rerunning
    them. ``on_start(jobs, store, executor)`` is called once before the sweep and may return the
    ``on_job`` callback of :func:`~mrta_opt.bench.runner.run_jobs` (``mrta bench`` prints its
    plan line and starts its heartbeat there). Read the rows with
    :meth:`mrta_opt.bench.store.Store.runs`, or write the report with
    :func:`mrta_opt.bench.report.write_report`."""
    jobs = bench_jobs(  # every refusal before the store file is made
        instances, solvers, seeds=seeds, time_limit=time_limit, params=params, policies=policies
    )
    with Store(db) as store:
        return _sweep(
            jobs,
            store,
            executor=executor,
            workers=workers,
            address=address,
            progress=progress,
            retry_errors=retry_errors,
            keep_stale=keep_stale,
            on_start=on_start,
        )


def bench_jobs(
    instances: Iterable[str | os.PathLike | Instance | InstanceRef],
    solvers: Sequence[Any],
    *,
    seeds: Iterable[int] = (0,),
    time_limit: float = 5.0,
    params: Mapping[str, Mapping[str, Any]] | None = None,
    policies: Sequence[str] = (),
) -> list[Job]:
    """The jobs :func:`run_bench` runs (its arguments of the same names); unknown names, bad
    seeds or limits raise :class:`~mrta_opt.errors.InputError` here, before any job runs."""
    from mrta_opt.solvers import registry

    if not (time_limit > 0):
        raise InputError("time_limit", f"expected a positive number of seconds, got {time_limit}")
    refs: list[InstanceRef] = []
    paths = []
    for item in instances:
        if isinstance(item, Instance):
            refs.append(InstanceRef.from_instance(item, set_name="python"))
        elif isinstance(item, InstanceRef):
            refs.append(item)
        else:
            paths.append(item)
    if paths:
        refs += load_instances(paths)
    if not refs:
        raise InputError("instances", "no instance given")
    for s in solvers:
        if isinstance(s, str):
            registry.get(s)  # unknown or unavailable names fail here, not in every job
    seed_list = [int(s) for s in seeds]
    jobs = make_jobs(refs, list(solvers), seed_list, float(time_limit), params) if solvers else []
    if policies:
        from mrta_opt.bench.dynamic import make_episode_jobs

        jobs += make_episode_jobs(refs, list(policies), seed_list, float(time_limit), params)
    return jobs


def _sweep(
    jobs: list[Job],
    store: Store,
    *,
    executor: str,
    workers: int | None,
    address: str | None,
    progress: bool | None,
    retry_errors: bool,
    keep_stale: bool,
    on_start: Callable[[Sequence[Job], Store, Any], Callable[[str, Job], None] | None] | None,
) -> RunSummary:
    from mrta_opt.bench.executors import make_executor
    from mrta_opt.bench.runner import run_jobs

    if retry_errors:
        store.delete_errors(j.key for j in jobs)  # this run's jobs only
    ex = make_executor(executor, workers, address)
    try:
        on_job = on_start(jobs, store, ex) if on_start is not None else None
        return run_jobs(jobs, store, ex, progress=progress, on_job=on_job, keep_stale=keep_stale)
    finally:
        ex.close()
