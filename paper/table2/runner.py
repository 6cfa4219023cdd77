"""Running Table 2: what a budget needs that the store lacks, through the benchmark runner."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

from paper.table2 import arms, build, render, store as S
from paper.table2.spec import SETS, Method, SetSpec, Settings, canon, settings_for


def _instances(spec: SetSpec, s: Settings, root: Path):
    """The set's instances: the committed files under ``<root>/instances`` (first
    ``s.instances``), or generated ones of ``s.sizes[spec.name]`` (seeds 0..instances-1)."""
    from mrta_opt.bench.jobs import InstanceRef, load_instances

    if spec.name in s.sizes:
        from mrta_opt.generate import generate

        n, m = s.sizes[spec.name]
        return [
            InstanceRef.from_instance(generate(spec.name, n=n, m=m, seed=k), set_name=spec.name)
            for k in range(s.instances or 10)
        ]
    refs = load_instances([root / "instances" / spec.name])
    return refs[: s.instances] if s.instances else refs


def _available(m: Method, kind: str) -> str | None:
    """None if the solver / policy loads here, else why not (one line)."""
    from mrta_opt.errors import InputError

    try:
        if kind == "static":
            from mrta_opt.solvers import registry

            registry.get(m.solver)
        else:
            from mrta_opt.dynamic.registry import make_policy

            make_policy(m.solver, time_limit=m.time_limit, params=dict(m.params) or None)
    except InputError as exc:
        return str(exc)
    return None


def _jobs(spec: SetSpec, refs, methods: Iterable[Method]):
    from mrta_opt.bench.jobs import Job

    kind = spec.kind
    return [
        Job(
            instance=ref,
            solver=m.solver,
            seed=int(seed),
            time_limit=float(m.time_limit),
            params=dict(m.params) or None,
            kind=kind,
        )
        for m in methods
        for ref in refs
        for seed in m.seeds
    ]


def _log(msg: str) -> None:
    import sys

    print(f"table2: {msg}", file=sys.stderr, flush=True)


def run(
    budget: Any,
    out_dir: str | Path,
    jobs: int = 1,
    *,
    runs_dir: str | Path | None = None,
    full_db: str | Path | None = None,
    root: str | Path = ".",
) -> dict[str, Any]:
    """Run what ``budget`` needs that the store lacks, then write the table files.

    ``root``: the checkout the table is built in (its ``instances/`` and ``reports/full``;
    relative checkpoint paths and the table's notes are relative to it), default the current
    directory; ``runs_dir``: where the training queue's checkpoints are (default
    :func:`~paper.table2.arms.default_runs_dir`); ``full_db``: the store reused for
    paper-static / paper-dynamic (default ``<root>/reports/full/results.sqlite``).
    Returns the table data (as written to ``table2.json``)."""
    from mrta_opt.bench.executors import make_executor
    from mrta_opt.bench.runner import run_jobs
    from mrta_opt.bench.store import Store

    s = settings_for(budget)
    root = Path(root).resolve()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs_dir = Path(runs_dir) if runs_dir is not None else arms.default_runs_dir(budget, s, root)
    full_db = Path(full_db) if full_db is not None else root / "reports" / "full" / "results.sqlite"
    db = out / "table2.sqlite"
    S.unpack_store(db)
    plan: list[tuple[SetSpec, list, list[Method], list[tuple[str, list[Method], str]]]] = []
    for spec in SETS:
        refs = _instances(spec, s, root)
        plan.append((spec, refs, arms.classical_methods(spec, s), arms.learned_methods(spec, s, runs_dir, root)))
    unavailable: dict[tuple[str, str], str] = {}
    checked: dict[tuple, str | None] = {}
    with Store(db) as store:
        ex = make_executor("inline" if jobs <= 1 else "local", None if jobs <= 1 else jobs)
        try:
            for spec, refs, classical, learned in plan:
                todo = [m for m in classical if m.source == "own"]
                todo += [m for _, ms, _ in learned for m in ms]
                ok = []
                for m in todo:
                    # a classical solver is checked once by name; a learned arm with its checkpoint
                    key = (spec.kind, m.solver) if m.group != "learned" else (spec.kind, m.solver, canon(m.params))
                    if key not in checked:
                        checked[key] = _available(
                            m
                            if m.group == "learned"
                            else Method(m.label, m.solver, {}, m.time_limit, m.seeds, m.group),
                            spec.kind,
                        )
                    why = checked[key]
                    if why is not None:
                        unavailable[(spec.name, m.label + "|" + canon(m.params))] = why
                        continue
                    ok.append(m)
                stale = S.drop_stale(store, [m for m in ok if m.group == "learned"], spec.kind, root)
                if stale:
                    _log(f"{spec.name}: {stale} runs of checkpoints rewritten since dropped")
                js = _jobs(spec, refs, ok)
                if js:
                    summary = run_jobs(js, store, ex, progress=False)
                    _log(f"{spec.name}: {summary.line()}")
        finally:
            ex.close()
        if s.reuse_full and full_db.is_file():
            S.copy_bounds(full_db, store, {ref.sha256 for spec, refs, _, _ in plan if spec.reused for ref in refs})
        data = build.table(
            s, plan, store, full_db if s.reuse_full and full_db.is_file() else None, unavailable, db, runs_dir, root
        )
    render.write_outputs(data, out)
    S.pack_store(db)
    return data
