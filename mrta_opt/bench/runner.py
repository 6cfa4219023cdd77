"""The benchmark runner: skip stored jobs, run the rest on an executor, re-check every plan
with the evaluator in the parent and store one row per job, one transaction each.

Killing the runner at any point loses at most the jobs in flight; running it again with the
same arguments runs exactly the jobs without a row (the claims the killed run left are cleared
first).

Every row records the code that made it and, for a learned solver, its checkpoint's hash
(:mod:`mrta_opt.bench.provenance`). A stored row made by other code or with another checkpoint
is stale: it is rerun (its row replaced) unless ``keep_stale``, and the summary says which.
Rows stored before provenance was recorded (unknown) are kept and counted.
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

from mrta_opt.bench.conditions import sweep_conditions
from mrta_opt.bench.jobs import InstanceRef, Job
from mrta_opt.bench.provenance import code_version, describe, solver_provenance
from mrta_opt.bench.store import Store, claim_lease
from mrta_opt.bench.worker import Payload
from mrta_opt.budget import PROMISE
from mrta_opt.evaluator import evaluate_indices
from mrta_opt.instance import Instance
from mrta_opt.tolerances import RECHECK_TOL, close, exceeds


@dataclass
class RunSummary:
    total: int = 0
    skipped: int = 0
    ran: int = 0
    ok: int = 0
    refused: int = 0
    errors: int = 0
    infeasible: int = 0
    #: Jobs run here whose row another run on the same store had stored first (theirs stands).
    not_stored: int = 0
    #: Jobs left to another live run on the same store that had claimed them (it is running them).
    claimed: int = 0
    integrity: list[str] = field(default_factory=list)
    elapsed: float = 0.0
    #: One line per group of stale stored rows: "12 rows made by other code (commit abc): rerun".
    stale: list[str] = field(default_factory=list)
    #: Stored rows of these jobs made before provenance was recorded (kept: unknown code).
    unknown: int = 0
    #: Owners (host:pid) of the claims a killed run had left, cleared before this run.
    reclaimed: list[str] = field(default_factory=list)

    @property
    def jobs_per_second(self) -> float:
        return self.ran / self.elapsed if self.elapsed > 0 else math.nan

    def line(self) -> str:
        return (
            f"{self.total} jobs: {self.skipped} already stored, {self.ran} run in {self.elapsed:.1f}s "
            f"({self.ok} ok, {self.refused} refused, {self.errors} errors, {self.infeasible} infeasible, "
            f"{len(self.integrity)} integrity failures)"
            + (
                f"; {self.not_stored} results not stored: another run on this store stored those jobs first"
                if self.not_stored
                else ""
            )
            + (f"; {self.claimed} jobs left to another run on this store that is running them" if self.claimed else "")
        )

    def notes(self) -> list[str]:
        """What the run did with stale rows, unknown provenance and a killed run's claims."""
        out = list(self.stale)
        if self.unknown:
            out.append(
                f"{self.unknown} row{'s' * (self.unknown != 1)} stored before code versions were recorded "
                "(provenance unknown): kept"
            )
        if self.reclaimed:
            owners = sorted(set(self.reclaimed))
            out.append(
                f"{len(self.reclaimed)} claim{'s' * (len(self.reclaimed) != 1)} left by a run that is gone "
                f"({', '.join(owners[:3])}{', ...' if len(owners) > 3 else ''}): cleared, its jobs run here"
            )
        return out


def progress_enabled() -> bool:
    """A bar on an interactive terminal; quiet in CI and when stderr is a file or pipe."""
    return sys.stderr.isatty() and not os.environ.get("CI")


def job_provenance(jobs: Sequence[Job], code: dict[str, Any] | None = None) -> dict[tuple, dict[str, Any]]:
    """job key -> the provenance columns its row gets (code version, checkpoint hash)."""
    code = code_version() if code is None else code
    per_solver: dict[tuple[str, str], dict[str, Any]] = {}
    out = {}
    for j in jobs:
        sk = (j.solver_name, j.params_json)
        if sk not in per_solver:
            prov = solver_provenance(j.solver, j.params) if j.kind == "static" else {}
            per_solver[sk] = {
                "code_commit": code.get("commit"),
                "code_dirty": code.get("dirty"),
                "code_tree": code.get("tree"),
                "code_version": code.get("version"),
                "checkpoint_sha256": prov.get("checkpoint_sha256"),
                "provenance": prov or None,
            }
        out[j.key] = per_solver[sk]
    return out


def stale_rows(
    jobs: Sequence[Job], store: Store, expected: dict[tuple, dict[str, Any]]
) -> tuple[dict[str, list[tuple]], int]:
    """Stored rows of ``jobs`` made by other code or another checkpoint, grouped by what
    differs ("other code (commit abc1234567)", "another checkpoint of nco (sha256 1a2b…)"),
    and the number of stored rows of unknown provenance."""
    stored = store.stored_provenance()
    groups: dict[str, list[tuple]] = {}
    unknown = 0
    for key in dict.fromkeys(j.key for j in jobs):
        if key not in stored:
            continue
        tree, commit, dirty, ckpt = stored[key]
        want = expected[key]
        if tree is None:
            unknown += 1
        elif tree != want["code_tree"]:
            groups.setdefault(f"other code (commit {describe(commit, dirty, tree)})", []).append(key)
        elif ckpt != want["checkpoint_sha256"]:
            groups.setdefault(f"another checkpoint of {key[2]} (sha256 {(ckpt or 'none')[:12]})", []).append(key)
    return groups, unknown


def run_jobs(
    jobs: Sequence[Job],
    store: Store,
    executor: Any,
    *,
    progress: bool | None = None,
    on_job: Callable[[str, Job], None] | None = None,
    keep_stale: bool = False,
    code: dict[str, Any] | None = None,
) -> RunSummary:
    """``on_job(status, job)`` is called after each stored row (e.g. a
    :class:`~mrta_opt.bench.progress.Heartbeat` off a terminal). ``keep_stale``: reuse stored
    rows made by other code or another checkpoint instead of rerunning them. ``code``: the
    code version to record (default: :func:`~mrta_opt.bench.provenance.code_version`)."""
    t0 = time.perf_counter()
    summary = RunSummary(total=len(jobs))
    summary.reclaimed = store.purge_stale_claims()
    expected = job_provenance(jobs, code)
    stale, summary.unknown = stale_rows(jobs, store, expected)
    for what, keys in stale.items():
        summary.stale.append(
            f"{len(keys)} row{'s' * (len(keys) != 1)} made by {what}: "
            + ("kept (--keep-stale)" if keep_stale else "rerun")
        )
    if stale and not keep_stale:
        store.delete_runs(k for keys in stale.values() for k in keys)
    done = store.existing_keys()
    todo: list[Job] = []
    seen: set[tuple] = set()
    for job in jobs:
        if job.key in done or job.key in seen:
            summary.skipped += 1
            continue
        seen.add(job.key)
        todo.append(job)
    for ref in {j.instance.sha256: j.instance for j in todo}.values():
        store.add_instance(ref)
    parsed: dict[str, Instance] = {}

    def payloads():  # consumed as workers free up: skips jobs another run has stored or is running
        for i, j in enumerate(todo):
            if store.has_run(j.key):
                summary.skipped += 1
                continue
            if not store.claim(j.key, lease_s=claim_lease(j.time_limit)):  # the executors' hard limit, and more
                summary.claimed += 1
                continue
            yield Payload(
                index=i,
                instance_sha256=j.instance.sha256,
                instance_text=j.instance.text,
                solver=j.solver,
                params=dict(j.params) if j.params else None,
                seed=j.seed,
                time_limit=j.time_limit,
                kind=j.kind,
            )

    bar = None
    if progress if progress is not None else progress_enabled():
        from tqdm import tqdm

        bar = tqdm(total=len(todo), unit="job", desc="mrta bench", dynamic_ncols=True)
    # the machine, threads, packages and workers these rows ran under (the report's Conditions)
    sweep = store.begin_sweep(sweep_conditions(todo, executor)) if todo else None
    try:
        for payload, result in executor.run(payloads()):
            job = todo[payload.index]
            sha = job.instance.sha256
            if sha not in parsed:
                parsed[sha] = job.instance.load()
            row = {**result_row(job, parsed[sha], result), **expected[job.key]}
            stored = store.insert_run(row)
            summary.ran += 1
            if not stored:  # another bench on this store stored this job first: its row stands
                summary.not_stored += 1
                if bar is not None:
                    bar.update(1)
                continue
            status = row["status"]
            summary.ok += status == "ok"
            summary.refused += status == "refused"
            summary.errors += status == "error"
            summary.infeasible += status == "ok" and row.get("feasible") is False
            if row.get("integrity"):
                summary.integrity.append(f"{job.instance.name}/{job.solver_name}/seed{job.seed}: {row['integrity']}")
            if on_job is not None:
                on_job(status, job)
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"{job.solver_name} {job.instance.name}"[:40], refresh=False)
    finally:
        if sweep is not None:
            store.end_sweep(sweep)
        store.release_claims()
        if bar is not None:
            bar.close()
    summary.elapsed = time.perf_counter() - t0
    return summary


def result_row(job: Job, inst: Instance, result: dict[str, Any]) -> dict[str, Any]:
    """The store row for one finished job; re-scores an 'ok' plan with the evaluator."""
    ref: InstanceRef = job.instance
    row: dict[str, Any] = {
        "kind": job.kind,
        "instance_sha256": ref.sha256,
        "instance_name": ref.name,
        "instance_set": ref.set_name,
        "n": ref.n,
        "m": ref.m,
        "k": ref.k,
        "solver": job.solver_name,
        "params": job.params_json,
        "seed": int(job.seed),
        "time_limit": float(job.time_limit),
        "status": result["status"],
        "versions": result.get("versions"),
        "host": result.get("host"),
        "error": result.get("error"),
    }
    if result["status"] != "ok":
        return row
    if job.kind == "dynamic":
        from mrta_opt.bench.dynamic import episode_row

        row.update(episode_row(inst, result))
        return row
    problems: list[str] = []
    routes = result.get("routes") or []
    try:
        ev = evaluate_indices(inst, routes)
    except (IndexError, TypeError, ValueError) as exc:
        problems.append(f"routes unreadable: {exc}")
        row.update(status="error", error=f"solver returned unreadable routes: {exc}", integrity="; ".join(problems))
        return row
    named = {inst.robot_ids[i]: [inst.task_ids[j] for j in r] for i, r in enumerate(routes)}
    reported = result.get("objective")
    if reported is not None and not close(reported, ev.objective, RECHECK_TOL):
        problems.append(f"worker objective {reported!r} != re-evaluated {ev.objective!r}")
    optimal = bool(result.get("optimal")) and ev.feasible
    bound = result.get("bound")
    if bound is not None and ev.feasible and exceeds(ev.objective, bound):
        problems.append(f"objective {ev.objective:.9g} exceeds the solver's own bound {bound:.9g}")
    if result.get("optimal") and not ev.feasible:
        problems.append("claimed optimal but infeasible")
    if not ev.feasible:
        problems.append("infeasible: " + "; ".join(v.message for v in ev.violations[:3]))
    runtime = result.get("runtime")
    # a run past the promise gets an integrity note: its result was not obtained within the
    # budget it is compared at
    if isinstance(runtime, (int, float)) and PROMISE.exceeded(runtime, job.time_limit):
        problems.append(
            f"runtime {runtime:.2f} s overran the time limit {job.time_limit:g} s (more than {PROMISE.text()})"
        )
    row.update(
        objective=ev.objective,
        reward=ev.reward,
        activation_cost=ev.activation_cost,
        distance_cost=ev.distance_cost,
        feasible=ev.feasible,
        optimal=optimal,
        bound=bound,
        runtime=result.get("runtime"),
        trace=result.get("trace") or [],
        routes=named,
        metrics=result.get("metrics"),
        integrity="; ".join(problems) or None,
    )
    return row


def available_solvers() -> list[str]:
    """Registered solvers that load here (``--solvers all``)."""
    from mrta_opt.errors import InputError
    from mrta_opt.solvers import registry

    out = []
    for name in registry.names():
        try:
            registry.get(name)
        except InputError:
            continue
        out.append(name)
    return out
