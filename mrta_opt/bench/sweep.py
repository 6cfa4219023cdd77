"""``mrta_opt.bench`` from Python: the jobs ``mrta bench`` would run, into the same resumable
results store, in one call::

    from mrta_opt import run_bench
    summary = run_bench(["instances/tiny"], ["greedy", "ortools"], seeds=range(3), time_limit=1, db="r.sqlite")
    print(summary.line())
"""

from __future__ import annotations

import os
from typing import Any, Iterable, Mapping, Sequence

from mrta_opt.bench.jobs import InstanceRef, load_instances, make_jobs
from mrta_opt.bench.runner import RunSummary
from mrta_opt.errors import InputError
from mrta_opt.instance import Instance


def run_bench(instances: Iterable[str | os.PathLike | Instance], solvers: Sequence[Any], *, seeds: Iterable[int] = (0,),
          time_limit: float = 5.0, db: str | os.PathLike = "results.sqlite",
          params: Mapping[str, Mapping[str, Any]] | None = None, workers: int | None = None,
          executor: str = "inline", progress: bool = False) -> RunSummary:
    """Run every (instance, solver, seed) job that ``db`` has no row for and store its row.

    ``instances``: folders (``manifest.json`` or ``*.json``), files, or :class:`Instance`
    objects (set name ``python``); ``solvers``: registered names or Solver objects;
    ``params``: solver name -> overrides. ``executor``: ``"inline"`` (this process, the
    default: works in a pasted snippet or a notebook), ``"local"`` (a pool of ``workers``
    processes; they are spawned, so a script must call this under ``if __name__ ==
    "__main__":``) or ``"ray"``. Read the rows with
    :meth:`mrta_opt.bench.store.Store.runs`, or write the report with
    :func:`mrta_opt.bench.report.write_report`."""
    from mrta_opt.bench.executors import make_executor
    from mrta_opt.bench.runner import run_jobs
    from mrta_opt.bench.store import Store
    from mrta_opt.solvers import registry

    if not (time_limit > 0):
        raise InputError("time_limit", f"expected a positive number of seconds, got {time_limit}")
    refs: list[InstanceRef] = []
    paths = []
    for item in instances:
        if isinstance(item, Instance):
            refs.append(InstanceRef.from_instance(item, set_name="python"))
        else:
            paths.append(item)
    if paths:
        refs += load_instances(paths)
    if not refs:
        raise InputError("instances", "no instance given")
    for s in solvers:
        if isinstance(s, str):
            registry.get(s)  # unknown or unavailable names fail here, not in every job
    jobs = make_jobs(refs, list(solvers), [int(s) for s in seeds], float(time_limit), params)
    with Store(db) as store:
        ex = make_executor(executor, workers)
        try:
            return run_jobs(jobs, store, ex, progress=progress)
        finally:
            ex.close()
