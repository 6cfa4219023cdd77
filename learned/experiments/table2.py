"""Table 2 of the paper (§5.3), reproduced and extended (issue 11, item 6).

Four instance sets: ``paper-table2`` (Env A, calibrated to Table 2: instances/README.md),
``paper-table2-dynamic`` (Env B, calibrated), ``paper-static`` and ``paper-dynamic``. Per
method and set: total return (the eq. 4 objective), return (rewards − activation costs) and
dis cost (distance cost), each mean ± std, the gap to the set's reference (a proven optimum,
the column-generation bound, ...: :func:`mrta_opt.bench.gaps.references`) and the decision
latency (median seconds per static solve, per allocation round in an episode).

Where the rows come from:

- classical static rows: the benchmark runner into ``<out_dir>/table2.sqlite`` (in git as
  ``table2.sqlite.gz``, restored before a rebuild; every plan
  re-scored by the evaluator); with the ``paper`` budget the ``paper-static`` rows are the
  stored runs of ``reports/full/results.sqlite`` (10 s per solve, seed 0; GA and PSO at their
  §5.3 defaults, which finish their iteration budgets within it), not rerun;
- dynamic rows: episodes of the simulator through the runner's episode jobs (rolling re-solve
  of the static solvers at ``round_limit`` s per round, the online auction, the nco policy),
  re-scored by replaying their event logs; ``paper-dynamic`` reuses reports/full's episodes
  (1 s per round) and adds the rolling policies those lack;
- learned rows: the checkpoints of the Table 2 training queue,
  ``<runs_dir>/table2-A/{three-layer,sac-flat,two-stage}/seed<k>/checkpoint.pt`` (Env A) and
  ``<runs_dir>/table2-B/{three-layer,two-stage}/seed<k>/checkpoint.pt`` (Env B), every seed,
  through the solvers / policies of those names (their ``checkpoint`` param). On
  ``paper-static`` / ``paper-dynamic`` the same checkpoints run zero-shot (trained on the
  calibrated family), beside the committed checkpoints ``learned/checkpoints/paper-*.pt``.
  No checkpoint: the row says "not trained", never a number.

Spreads: ``std`` is over every run of the row (instances × seeds); for a method with several
seeds (training seeds of the learned arms, solver seeds of GA / PSO) ``seed std`` is the std
of the per-seed means over the instances. Both are population std (ddof = 0), as in the
calibration table.

``run(budget, out_dir)`` writes ``table2.md``, ``table2.csv``, ``table2.tex`` and
``table2.json`` (every run's values: what :func:`claim_rows` reads) in ``out_dir``.
"""

from __future__ import annotations

import csv
import dataclasses
import gzip
import io
import json
import math
import re
import statistics
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from mrta_opt.io import write_atomic

ROOT = Path(__file__).resolve().parents[2]
FULL_DB = ROOT / "reports" / "full" / "results.sqlite"

# ---------------------------------------------------------------- the paper's Table 2
#: (mean, std or None) per env, method and metric; N/A cells are absent.
PAPER: dict[str, dict[str, dict[str, tuple[float, float | None]]]] = {
    "A": {
        "three-layer": {"total": (263.5, 10.2), "return": (465.6, 11.6), "dis": (202.1, 10.7)},
        "sac-flat": {"total": (182.3, 20.3), "return": (357.0, 19.2), "dis": (174.7, 18.5)},
        "ga": {"total": (224.2, 0.2), "return": (412.4, 0.2), "dis": (188.2, 0.2)},
        "pso": {"total": (261.0, None), "return": (427.0, None), "dis": (166.0, None)},
        "auction": {"total": (212.0, None), "return": (399.0, None), "dis": (187.0, None)},
    },
    "B": {
        "three-layer": {"total": (484.7, 40.6), "return": (801.2, 36.1), "dis": (316.5, 39.2)},
        "auction": {"total": (417.0, None), "return": (722.0, None), "dis": (305.0, None)},
        "two-stage": {"total": (344.2, 34.6), "return": (783.6, 37.1), "dis": (439.4, 38.2)},
    },
}
#: Table 2's column names for our methods.
PAPER_NAMES = {"three-layer": "Our", "sac-flat": "SAC", "ga": "GA", "pso": "PSO", "auction": "Auction",
               "two-stage": "Two-Stage"}
#: The baselines the calibration fitted (instances/README.md): env -> methods.
CALIBRATED = {"A": ("ga", "pso", "auction"), "B": ("auction",)}
METRICS = (("total", "total return"), ("return", "return"), ("dis", "dis cost"))


# ---------------------------------------------------------------- settings
@dataclass(frozen=True)
class Settings:
    """How much of Table 2 a budget runs. Times are wall-clock limits per solve (per round in
    episodes); GA and PSO get a limit far above their need so they finish their iteration
    budgets (the calibration's condition)."""

    name: str
    #: first N instances of each set (None: all ten)
    instances: int | None = None
    static_limit: float = 10.0  # ortools, pyvrp
    quick_limit: float = 10.0  # auction, cbba, greedy, nco, learned: they finish far sooner
    meta_limit: float = 60.0  # ga, pso
    meta_seeds: tuple[int, ...] = (0, 1, 2)
    #: solver -> params overrides for GA / PSO ({}: the §5.3 defaults)
    meta_params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    round_limit: float = 1.0
    dynamic_policies: tuple[str, ...] = ("auction", "rolling:greedy", "rolling:auction", "rolling:cbba", "nco",
                                         "rolling:ortools", "rolling:pyvrp", "rolling:ga", "rolling:pso")
    static_solvers: tuple[str, ...] = ("ga", "pso", "auction", "cbba", "greedy", "nco", "ortools", "pyvrp")
    exact: tuple[str, ...] = ("milp", "cpsat", "bnp")
    exact_limit: float = 60.0
    #: column-generation bound: seconds per instance and in all (0: only cached bounds)
    colgen_limit: float = 60.0
    colgen_budget: float = 1800.0
    #: paper-static / paper-dynamic rows from reports/full/results.sqlite
    reuse_full: bool = True
    #: family -> (n, m): evaluate on generated instances of these sizes (seeds 0..instances-1)
    #: instead of the committed sets (the tiny budget trains on small instances)
    sizes: Mapping[str, tuple[int, int]] = field(default_factory=dict)


PAPER_SETTINGS = Settings("paper")
TINY_SETTINGS = Settings(
    "tiny", instances=2, static_limit=0.3, quick_limit=2.0, meta_limit=5.0, meta_seeds=(0,),
    meta_params={"ga": {"generations": 20}, "pso": {"iterations": 20}}, round_limit=0.1,
    dynamic_policies=("auction", "rolling:greedy"),
    static_solvers=("ga", "pso", "auction", "cbba", "greedy", "ortools", "pyvrp"), exact=("milp",),
    exact_limit=2.0, colgen_limit=2.0, colgen_budget=10.0, reuse_full=False)


def settings_for(budget: Any) -> Settings:
    """``budget``: a name ("tiny", or any other: the full table), a :class:`Settings`, or a
    budget of the experiment harness (:class:`learned.experiments.budget.Budget`: its name, and
    for ``tiny`` its instance sizes)."""
    if isinstance(budget, Settings):
        return budget
    name = budget if isinstance(budget, str) else getattr(budget, "name", None)
    if not isinstance(name, str) or not name:
        from mrta_opt.errors import InputError
        raise InputError("budget", f"expected a budget name, got {budget!r}")
    if name != "tiny":
        return Settings(name)
    sizes = {k: tuple(v) for k, v in dict(getattr(budget, "sizes", None) or {}).items()
             if k in {spec.name for spec in SETS}}
    return dataclasses.replace(TINY_SETTINGS, sizes=sizes)


def default_runs_dir(budget: Any, s: Settings) -> Path:
    """Where the training queue put the checkpoints: the budget's ``runs_dir`` when it has
    one, else ``runs/<budget name>``."""
    d = getattr(budget, "runs_dir", None)
    p = Path(d) if d else Path("runs") / s.name
    return p if p.is_absolute() else ROOT / p


# ---------------------------------------------------------------- sets and methods
@dataclass(frozen=True)
class SetSpec:
    name: str
    kind: str  # "static" | "dynamic"
    env: str  # "A" | "B": which Table 2 environment (and which training arms) it belongs to
    calibrated: bool  # the Table 2 family itself (else the arms run zero-shot)
    reused: bool  # rows from reports/full under the paper budget
    title: str


SETS = (
    SetSpec("paper-table2", "static", "A", True, False,
            "paper-table2 (Env A, calibrated to Table 2: n 20, m 12, K 3, all robots at t = 0)"),
    SetSpec("paper-table2-dynamic", "dynamic", "B", True, False,
            "paper-table2-dynamic (Env B, calibrated: n 100, 15 robots arriving 2–3 per 30, at most 6 active)"),
    SetSpec("paper-static", "static", "A", False, True, "paper-static (Env A shape: n 40, m 8, K 3)"),
    SetSpec("paper-dynamic", "dynamic", "B", False, True,
            "paper-dynamic (Env B shape: n 50, 15 robots arriving 2–3 per 30, at most 6 active)"),
)
LEARNED_ARMS = {"A": ("three-layer", "sac-flat", "two-stage"), "B": ("three-layer", "two-stage")}
#: The nco rows: the committed policy (not trained for Table 2).
NCO_NOTE = ("committed checkpoint learned/checkpoints/nco.pt, trained on paper-static, uniform, clustered, "
            "limited-robots (n 20–100)")
#: Extra params per learned arm (beside ``checkpoint``): the faithful decode is the default.
LEARNED_PARAMS: dict[str, dict[str, Any]] = {}


@dataclass(frozen=True)
class Method:
    """One row's runs: a registered solver / policy with fixed params, time limit and seeds."""

    label: str
    solver: str
    params: Mapping[str, Any]
    time_limit: float
    seeds: tuple[int, ...]
    group: str  # "baseline" | "learned" | "exact"
    source: str = "own"  # "own" (this table's store) | "full" (reports/full)
    note: str = ""


def _canon(params: Mapping[str, Any] | None) -> str:
    return json.dumps(dict(params or {}), sort_keys=True, separators=(",", ":"))


def classical_methods(spec: SetSpec, s: Settings) -> list[Method]:
    """The runner's solvers / policies on ``spec`` under ``s`` (learned arms excluded)."""
    reuse = spec.reused and s.reuse_full
    out: list[Method] = []
    if spec.kind == "static":
        if reuse:  # reports/full: 10 s per solve, seed 0, §5.3 defaults
            for name in (*s.static_solvers, *s.exact):
                out.append(Method(name, name, {}, 10.0, (0,), "exact" if name in s.exact else "baseline",
                                  "full"))
            out.append(Method("three-layer (committed paper-static.pt)", "three-layer", {}, 10.0, (0,), "learned",
                              "full", "the checkpoint committed before this issue (packing decode)"))
            return out
        for name in s.static_solvers:
            if name in ("ga", "pso"):
                out.append(Method(name, name, dict(s.meta_params.get(name, {})), s.meta_limit, s.meta_seeds,
                                  "baseline"))
            elif name in ("ortools", "pyvrp"):
                out.append(Method(name, name, {}, s.static_limit, (0,), "baseline"))
            else:
                out.append(Method(name, name, {}, s.quick_limit, (0,), "baseline"))
        out += [Method(name, name, {}, s.exact_limit, (0,), "exact") for name in s.exact]
        return out
    full_dyn = ("auction", "nco", "rolling:ga", "rolling:greedy", "rolling:ortools", "rolling:pyvrp")
    for name in s.dynamic_policies:
        out.append(Method(name, name, {}, 1.0 if reuse else s.round_limit, (0,), "baseline",
                          "full" if reuse and name in full_dyn else "own"))
    if reuse:
        out.append(Method("three-layer (committed paper-dynamic.pt)", "three-layer", {}, 1.0, (0,), "learned",
                          "full", "the checkpoint committed before this issue"))
    return out


def checkpoints(runs_dir: Path, env: str, arm: str) -> list[tuple[int, Path]]:
    """(training seed, checkpoint) of one arm, by seed."""
    folder = runs_dir / f"table2-{env}" / arm
    out = []
    for p in folder.glob("seed*/checkpoint.pt"):
        m = re.fullmatch(r"seed(\d+)", p.parent.name)
        if m:
            out.append((int(m.group(1)), p))
    return sorted(out)


def training_state(ckpt: Path) -> tuple[int, int] | None:
    """(episodes done, episodes asked) of the training queue's run beside a checkpoint: its
    ``spec.json`` asks, its ``run.json`` says what is done (none yet: 0). None when the folder
    has no ``spec.json`` (a checkpoint put there by hand counts as final)."""
    try:
        asked = int(json.loads((ckpt.parent / "spec.json").read_text(encoding="utf-8"))["config"]["episodes"])
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, TypeError):
        return 0, 1  # being written: not final
    try:
        done = int(json.loads((ckpt.parent / "run.json").read_text(encoding="utf-8"))["episodes_done"])
    except (OSError, ValueError, KeyError, TypeError):
        done = 0
    return done, asked


def training_note(ckpt: Path) -> str:
    """What the training run asked (episodes, the Global layer's decode, the reward scale),
    from its spec.json; '' without one."""
    try:
        cfg = json.loads((ckpt.parent / "spec.json").read_text(encoding="utf-8"))["config"]
    except (OSError, ValueError, KeyError, TypeError):
        return ""
    keys = ("episodes", "global_decode", "reward_scale", "dynamic_scale", "alpha")
    return "trained: " + ", ".join(f"{k} {cfg[k]}" for k in keys if k in cfg)


def _path_param(p: Path) -> str:
    """A checkpoint as the ``checkpoint`` param: relative to the repository when inside it."""
    p = p.resolve()
    try:
        return str(p.relative_to(ROOT))
    except ValueError:
        return str(p)


def learned_methods(spec: SetSpec, s: Settings, runs_dir: Path) -> list[tuple[str, list[Method], str]]:
    """(arm, one Method per trained seed, note) for each learned arm of the set's env; a seed
    still training (its run.json short of its spec.json's episodes) is left out, and said so."""
    out = []
    for arm in LEARNED_ARMS[spec.env]:
        ms, partial = [], []
        for seed, p in checkpoints(runs_dir, spec.env, arm):
            state = training_state(p)
            if state is not None and state[0] < state[1]:
                partial.append(f"seed{seed} still training ({state[0]} of {state[1]} episodes): not evaluated")
                continue
            ms.append(Method(arm, arm, {**LEARNED_PARAMS.get(arm, {}), "checkpoint": _path_param(p)},
                             s.quick_limit if spec.kind == "static" else s.round_limit, (0,), "learned", "own",
                             f"seed{seed}"))
        notes = [] if spec.calibrated else [
            f"zero-shot: trained on paper-table2{'-dynamic' if spec.env == 'B' else ''}"]
        if ms:
            notes.append(training_note(ROOT / ms[0].params["checkpoint"]))
        out.append((arm, ms, "; ".join(x for x in notes + partial if x)))
    return out


def drop_stale(store, methods: Iterable[Method], kind: str) -> int:
    """Delete stored runs of learned methods made before their checkpoint file was last
    written (a retrained checkpoint at the same path is a new policy: rerun it)."""
    from datetime import datetime, UTC
    n = 0
    for m in methods:
        p = Path(m.params["checkpoint"])
        p = p if p.is_absolute() else ROOT / p
        if not p.is_file():
            continue
        written = datetime.fromtimestamp(p.stat().st_mtime, UTC).isoformat(timespec="microseconds")
        cur = store.conn.execute("DELETE FROM runs WHERE kind = ? AND solver = ? AND params = ? AND created_at < ?",
                                 (kind, m.solver, _canon(m.params), written))
        n += cur.rowcount
    return n


# ---------------------------------------------------------------- running
def _instances(spec: SetSpec, s: Settings):
    """The set's instances: the committed files (first ``s.instances``), or generated ones
    of ``s.sizes[spec.name]`` (seeds 0..instances-1)."""
    from mrta_opt.bench.jobs import InstanceRef, load_instances
    if spec.name in s.sizes:
        from mrta_opt.generate import generate
        n, m = s.sizes[spec.name]
        return [InstanceRef.from_instance(generate(spec.name, n=n, m=m, seed=k), set_name=spec.name)
                for k in range(s.instances or 10)]
    refs = load_instances([ROOT / "instances" / spec.name])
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
    return [Job(instance=ref, solver=m.solver, seed=int(seed), time_limit=float(m.time_limit),
                params=dict(m.params) or None, kind=kind)
            for m in methods for ref in refs for seed in m.seeds]


def _log(msg: str) -> None:
    import sys
    print(f"table2: {msg}", file=sys.stderr, flush=True)


def run(budget: Any, out_dir: str | Path, jobs: int = 1, *, runs_dir: str | Path | None = None,
        full_db: str | Path | None = None) -> dict[str, Any]:
    """Run what ``budget`` needs that the store lacks, then write the table files.

    ``runs_dir``: where the training queue's checkpoints are (default :func:`default_runs_dir`);
    ``full_db``: the store reused for paper-static / paper-dynamic (default reports/full).
    Returns the table data (as written to ``table2.json``)."""
    from mrta_opt.bench.executors import make_executor
    from mrta_opt.bench.runner import run_jobs
    from mrta_opt.bench.store import Store

    s = settings_for(budget)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs_dir = Path(runs_dir) if runs_dir is not None else default_runs_dir(budget, s)
    full_db = Path(full_db) if full_db is not None else FULL_DB
    db = out / "table2.sqlite"
    unpack_store(db)
    plan: list[tuple[SetSpec, list, list[Method], list[tuple[str, list[Method], str]]]] = []
    for spec in SETS:
        refs = _instances(spec, s)
        plan.append((spec, refs, classical_methods(spec, s), learned_methods(spec, s, runs_dir)))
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
                    key = (spec.kind, m.solver) if m.group != "learned" else (spec.kind, m.solver, _canon(m.params))
                    if key not in checked:
                        checked[key] = _available(m if m.group == "learned" else
                                                  Method(m.label, m.solver, {}, m.time_limit, m.seeds, m.group),
                                                  spec.kind)
                    if checked[key] is not None:
                        unavailable[(spec.name, m.label + "|" + _canon(m.params))] = checked[key]
                        continue
                    ok.append(m)
                stale = drop_stale(store, [m for m in ok if m.group == "learned"], spec.kind)
                if stale:
                    _log(f"{spec.name}: {stale} runs of checkpoints rewritten since dropped")
                js = _jobs(spec, refs, ok)
                if js:
                    summary = run_jobs(js, store, ex, progress=False)
                    _log(f"{spec.name}: {summary.line()}")
        finally:
            ex.close()
        if s.reuse_full and full_db.is_file():
            _copy_bounds(full_db, store, {ref.sha256 for spec, refs, _, _ in plan if spec.reused for ref in refs})
        data = _build(s, plan, store, full_db if s.reuse_full and full_db.is_file() else None, unavailable, db,
                      runs_dir)
    write_outputs(data, out)
    pack_store(db)
    return data


def unpack_store(db: Path) -> bool:
    """The store travels in git as ``table2.sqlite.gz`` (its dynamic rows hold every episode's
    events: 9 MB raw, 1.3 MB gzipped; the raw file is ignored): restore it when only the
    archive is here, so a rebuild keeps the stored runs. Returns whether it did."""
    gz = db.with_name(db.name + ".gz")
    if db.exists() or not gz.is_file():
        return False
    with gzip.open(gz, "rb") as fh:
        write_atomic(db, fh.read())
    return True


def pack_store(db: Path) -> None:
    """Write ``table2.sqlite.gz`` beside the store (atomically; mtime 0, so the same store
    gives the same bytes)."""
    if db.is_file():
        write_atomic(db.with_name(db.name + ".gz"), gzip.compress(db.read_bytes(), 9, mtime=0))


def _copy_bounds(full_db: Path, store, shas: set[str]) -> None:
    """The reused sets' cached bounds (relaxation, column generation) into this store, so its
    references do not recompute them."""
    from mrta_opt.bench.gaps import COLGEN_KEY
    from mrta_opt.bench.store import Store
    with Store(full_db, readonly=True) as full:
        for sha in shas:
            for key in (sha, sha + COLGEN_KEY):
                row = full.bound(key)
                if row is not None and store.bound(key) is None:
                    store.put_bound(key, row["value"], row["method"], row["runtime"], row["error"])


# ---------------------------------------------------------------- building the table
def _values(r, refs, spec: SetSpec, train_seed: int | None) -> dict[str, Any]:
    from mrta_opt.bench.gaps import gap
    ref = refs.get(r.instance_sha256)
    g = None
    if ref is not None and ref.value is not None and r.status == "ok" and r.feasible:
        g = gap(ref.value, r.objective)
    if spec.kind == "dynamic":
        lat = (r.metrics or {}).get("round_latencies_s") or []
        latency = float(statistics.median(lat)) if lat else None
    else:
        latency = r.runtime
    return {"instance": r.instance_name, "seed": r.seed if train_seed is None else train_seed,
            "total": r.objective, "return": r.reward - r.activation_cost, "dis": r.distance_cost,
            "gap": g, "ref_kind": ref.kind if ref else "none", "latency": latency, "runtime": r.runtime,
            "time_limit": r.time_limit}


def _stats(xs: Sequence[float]) -> dict[str, float | None]:
    if not xs:
        return {"mean": None, "std": None}
    return {"mean": float(statistics.fmean(xs)), "std": float(statistics.pstdev(xs))}


def summarise(values: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Means, stds (over runs) and seed stds (over per-seed means) of one row's runs."""
    out: dict[str, Any] = {"runs": len(values), "seeds": sorted({v["seed"] for v in values}),
                           "instances": len({v["instance"] for v in values})}
    for key in ("total", "return", "dis", "gap"):
        xs = [v[key] for v in values if v[key] is not None]
        st = _stats(xs)
        per_seed = defaultdict(list)
        for v in values:
            if v[key] is not None:
                per_seed[v["seed"]].append(v[key])
        st["seed_std"] = (float(statistics.pstdev([statistics.fmean(x) for x in per_seed.values()]))
                          if len(per_seed) > 1 else None)
        out[key] = st
    lat = [v["latency"] for v in values if v["latency"] is not None]
    out["latency_s"] = float(statistics.median(lat)) if lat else None
    kinds = defaultdict(int)
    for v in values:
        kinds[v["ref_kind"]] += 1
    out["ref_kinds"] = dict(kinds)
    return out


def _build(s: Settings, plan, store, full_db: Path | None, unavailable, db: Path, runs_dir: Path) -> dict[str, Any]:
    from mrta_opt.bench.gaps import references, cached_colgen_bound
    from mrta_opt.bench.store import Store

    own_runs = store.runs()
    if s.colgen_limit > 0:  # the cheap relaxation bound of every instance first (references()
        # spends one budget on both, and the column generation would use it up)
        from mrta_opt.bench.gaps import cached_bound
        for _spec, refs, _, _ in plan:
            for ref in refs:
                cached_bound(store, ref.sha256)
    own_refs = references(store, own_runs, bounds=s.colgen_limit > 0, colgen_limit_s=s.colgen_limit,
                          colgen_budget_s=s.colgen_budget, bound_budget_s=60.0 if s.colgen_limit > 0 else 0.0)
    full_runs, full_refs = [], {}
    if full_db is not None:
        with Store(full_db, readonly=True) as full:
            full_runs = [r for r in full.runs() if r.instance_set in {p[0].name for p in plan if p[0].reused}]
            full_refs = references(full, full.runs(), bounds=False)
    sets_out = []
    for spec, refs, classical, learned in plan:
        names = {ref.name for ref in refs}
        shas = [ref.sha256 for ref in refs]
        use_full = spec.reused and full_db is not None
        refs_map = full_refs if use_full else own_refs
        rows = []

        for m in classical:
            rs = _select(full_runs if m.source == "full" else own_runs, spec, names, m)
            why = unavailable.get((spec.name, m.label + "|" + _canon(m.params)))
            rows.append(_row(m.label, m.group, m, rs, refs_map, spec, None, why, m.note))
        for arm, ms, note in learned:
            if not ms:
                where = f"no finished checkpoint under {_path_param(runs_dir / f'table2-{spec.env}' / arm)}"
                rows.append({"method": arm, "group": "learned", "status": "not trained",
                             "note": "; ".join(x for x in (where, note) if x)})
                continue
            vals, errors, whys = [], [], []
            for m in ms:
                why = unavailable.get((spec.name, m.label + "|" + _canon(m.params)))
                if why:
                    whys.append(why)
                    continue
                seed = int(m.note[4:])
                for r in _select(own_runs, spec, names, m):
                    if r.status == "ok" and r.feasible:
                        vals.append(_values(r, refs_map, spec, seed))
                    else:
                        errors.append(r)
            label = arm + ("" if spec.calibrated else " (Table 2 checkpoints)")
            rows.append(_finish(label, "learned", vals, errors, whys,
                                "; ".join(x for x in (note, f"training seeds {', '.join(m.note[4:] for m in ms)}")
                                          if x)))
        rows.append(_reference_row(spec, shas, refs_map, full_runs if use_full else own_runs))
        if spec.kind == "static" and not use_full:
            cg = []
            for sha in shas:
                b = cached_colgen_bound(store, sha, allow_compute=s.colgen_limit > 0, time_limit=s.colgen_limit)
                if b is not None:
                    cg.append(b[0])
            if cg:
                rows.append({"method": "colgen bound", "group": "exact", "status": "ok",
                             "note": f"column-generation upper bound on {len(cg)}/{len(shas)} instances "
                                     f"(≤ {s.colgen_limit:g} s each)",
                             "runs": len(cg), "total": {**_stats(cg), "seed_std": None}})
        sets_out.append({"set": spec.name, "kind": spec.kind, "env": spec.env, "calibrated": spec.calibrated,
                         "title": spec.title if spec.name not in s.sizes else
                         f"{spec.name} (budget {s.name}: generated instances, n {s.sizes[spec.name][0]}, "
                         f"m {s.sizes[spec.name][1]})", "instances": sorted(names),
                         "source": ("reports/full/results.sqlite (reused) + " if use_full else "") + _path_param(db),
                         "rows": rows})
    from mrta_opt.bench.gaps import integrity_failures
    failures = integrity_failures(store, own_runs, own_refs)
    return {"format": "mrta-table2/1", "budget": s.name, "integrity_failures": failures,
            "settings": {k: (list(v) if isinstance(v, tuple) else v) for k, v in s.__dict__.items()},
            "sets": sets_out, "paper": PAPER}


def _select(pool, spec: SetSpec, names: set[str], m: Method) -> list:
    """The stored runs of method ``m`` on the chosen instances of ``spec``."""
    return [r for r in pool if r.instance_set == spec.name and r.instance_name in names
            and r.kind == spec.kind and r.solver == m.solver and _canon(r.params) == _canon(m.params)
            and r.time_limit == m.time_limit and r.seed in m.seeds]


def _row(label, group, m: Method, rs, refs_map, spec, train_seed, why, note) -> dict[str, Any]:
    if why:
        return {"method": label, "group": group, "status": "not available", "note": why}
    vals = [_values(r, refs_map, spec, train_seed) for r in rs if r.status == "ok" and r.feasible]
    errors = [r for r in rs if not (r.status == "ok" and r.feasible)]
    notes = [note] if note else []
    if m.solver in ("ga", "pso") and vals:
        capped = sum(1 for v in vals if v["runtime"] is not None and v["runtime"] > 0.9 * v["time_limit"])
        params = _canon(m.params) if m.params else "§5.3 defaults"
        notes.append(f"{params}; " + ("every run finished its iteration budget" if not capped
                                      else f"{capped} runs stopped at the time limit"))
    if m.solver == "nco":
        notes.append(NCO_NOTE + ("" if spec.name == "paper-static" else ": not on this family"))
    if m.source == "full":
        notes.append("reports/full run")
    notes.append(f"{m.time_limit:g} s per {'solve' if spec.kind == 'static' else 'round'}")
    return _finish(label, group, vals, errors, [], "; ".join(notes))


def _finish(label, group, vals, errors, whys, note) -> dict[str, Any]:
    if not vals:
        status = ("not available" if whys else "refused" if errors and all(e.status == "refused" for e in errors)
                  else "failed" if errors else "not run")
        why = whys[0] if whys else (errors[0].error or errors[0].status) if errors else "no stored runs"
        return {"method": label, "group": group, "status": status, "note": f"{note}; {why}".strip("; ")}
    row = {"method": label, "group": group, "status": "ok", "note": note, **summarise(vals), "values": vals}
    if errors or whys:
        row["note"] += f"; {len(errors) + len(whys)} runs missing or failed"
    return row


def _reference_row(spec: SetSpec, shas, refs_map, runs) -> dict[str, Any]:
    """Per instance the reference value: a proven optimum (its plan's return and dis cost) or
    an upper bound (total return only)."""
    kinds = defaultdict(int)
    sources: set[str] = set()
    total, ret, dis = [], [], []
    for sha in shas:
        ref = refs_map.get(sha)
        if ref is None or ref.value is None:
            continue
        kinds[ref.kind] += 1
        sources.add(re.sub(r"[;(].*", "", ref.source).strip())
        total.append(ref.value)
        if ref.kind in ("certified", "proven"):
            best = [r for r in runs if r.instance_sha256 == sha and r.kind == "static" and r.status == "ok"
                    and r.feasible and r.optimal]
            if best:
                b = max(best, key=lambda r: r.objective)
                ret.append(b.reward - b.activation_cost)
                dis.append(b.distance_cost)
    if not total:
        return {"method": "reference", "group": "exact", "status": "not run", "note": "no reference"}
    label = ("exact optimum" if set(kinds) <= {"certified", "proven"} else
             "upper bound" if set(kinds) <= {"colgen bound", "bound"} else "reference")
    row = {"method": label, "group": "exact", "status": "ok", "runs": len(total), "ref_kinds": dict(kinds),
           "note": ", ".join(f"{k}: {v}" for k, v in sorted(kinds.items()))
           + f" ({'; '.join(sorted(sources))})"
           + ("; no column-generation bound within its time limit on these (no exact pricing round finished)"
              if "bound" in kinds else "")
           + ("; the static relaxation (arrivals ignored) bounds every episode" if spec.kind == "dynamic" else ""),
           "total": {**_stats(total), "seed_std": None}}
    if len(ret) == len(total):
        row["return"] = {**_stats(ret), "seed_std": None}
        row["dis"] = {**_stats(dis), "seed_std": None}
    return row


# ---------------------------------------------------------------- writing
def _fmt(st: Mapping[str, Any] | None, pct: bool = False) -> str:
    if not st or st.get("mean") is None:
        return "—"
    f = 100.0 if pct else 1.0
    u = " %" if pct else ""
    txt = f"{f * st['mean']:.1f}" + (f" ± {f * st['std']:.1f}" if st.get("std") is not None else "") + u
    if st.get("seed_std") is not None:
        txt += f" (seeds ± {f * st['seed_std']:.1f})"
    return txt


def _paper_cell(env: str, method: str, metric: str) -> str:
    v = PAPER.get(env, {}).get(method, {}).get(metric)
    if v is None:
        return "N/A"
    return f"{v[0]:g}" + (f" ± {v[1]:g}" if v[1] is not None else "")


def _find(data, set_name, method) -> dict[str, Any] | None:
    for st in data["sets"]:
        if st["set"] == set_name:
            for r in st["rows"]:
                if r["method"] == method:
                    return r
    return None


def calibration_rows(data) -> list[dict[str, Any]]:
    """Table 2's calibrated baseline figures against ours on the calibrated sets (solver /
    episode seed 0, the calibration's condition)."""
    out = []
    for env, set_name in (("A", "paper-table2"), ("B", "paper-table2-dynamic")):
        for method in CALIBRATED[env]:
            r = _find(data, set_name, method)
            vals = [v for v in (r or {}).get("values", []) if v["seed"] == 0]
            for metric, name in METRICS:
                paper = PAPER[env][method][metric][0]
                xs = [v[metric] for v in vals]
                st = _stats(xs)
                out.append({"env": env, "method": method, "metric": name, "paper": paper, "ours": st["mean"],
                            "std": st["std"], "n": len(xs),
                            "rel_error": None if st["mean"] is None else st["mean"] / paper - 1.0})
    return out


def markdown(data, out: Path | None = None) -> str:
    """table2.md from ``data`` (table2.json); with ``out``, the distance-blind ceiling section
    (:mod:`learned.experiments.ceiling`, from ``out/ceiling.csv``) follows paper-table2's table."""
    L = ["# Table 2, reproduced and extended", "",
         f"Built by `learned.experiments.table2.run` (budget `{data['budget']}`). Total return = the "
         "eq. 4 objective (rewards − activation − distance cost, recomputed by the evaluator / the "
         "episode replay); return = rewards − activation costs; dis cost = distance cost (the reading "
         "under which Table 2 adds up: instances/README.md). Mean ± std over every run of a row "
         "(instances × seeds, ddof 0); \"seeds ±\" is the std of the per-seed means (training seeds "
         "for learned arms, solver seeds for GA / PSO). Gap = (reference − total) / |reference| against "
         "the set's reference (`mrta_opt.bench.gaps`: a proven optimum, else the column-generation "
         "upper bound); latency = median seconds per solve (static) or per allocation round "
         "(episodes). Runs on 2 shared, loaded CPU cores.", "",
         f"Rebuild (resumable: stored runs are kept, a rewritten checkpoint is rerun): `.venv/bin/python -m "
         f"learned.experiments.table2 --budget {data['budget']} --out reports/paper`.", ""]
    fails = data.get("integrity_failures") or []
    L += [f"Integrity (`mrta_opt.bench.gaps.integrity_failures` over this table's store: infeasible plans, "
          f"re-check mismatches, runs above a proven optimum or a bound): {len(fails)} failures."
          + "".join(f"\n- {f}" for f in fails[:10]), ""]
    cal = calibration_rows(data)
    meta = data["settings"].get("meta_params") or {}
    how = ("GA (1000 generations × 50), PSO (1000 iterations × 50) and the auction at the paper's §5.3 "
           "settings" if not meta else
           f"GA / PSO at this budget's reduced settings {json.dumps(meta)} (not the calibration's §5.3 "
           "settings: the figures below do not test the calibration) and the auction")
    L += ["## Calibration: Table 2's baseline figures against ours", "",
          f"{how} on `paper-table2`, the online auction on `paper-table2-dynamic`; solver / episode "
          "seed 0, as in the calibration (instances/README.md).", "",
          "| env | baseline | metric | Table 2 | ours | rel. error |", "|---|---|---|---|---|---|"]
    for c in cal:
        ours = "—" if c["ours"] is None else f"{c['ours']:.1f} ± {c['std']:.1f}"
        err = "—" if c["rel_error"] is None else f"{100 * c['rel_error']:+.1f} %"
        L.append(f"| {c['env']} | {c['method']} | {c['metric']} | {c['paper']:g} | {ours} | {err} |")
    L += [""]
    for env, set_name in (("A", "paper-table2"), ("B", "paper-table2-dynamic")):
        L += [f"## Table 2, Env {env}: the paper against ours on `{set_name}`", "",
              "| method (paper's column) | total return: paper | ours | return: paper | ours | "
              "dis cost: paper | ours |", "|---|---|---|---|---|---|---|"]
        shown = ("three-layer", "sac-flat", "ga", "pso", "auction", "two-stage") if env == "A" else (
            "three-layer", "auction", "two-stage")
        for method in shown:
            r = _find(data, set_name, method)
            cells = []
            for metric, _ in METRICS:
                cells.append(_paper_cell(env, method, metric))
                cells.append(_fmt(r.get(metric)) if r and r.get("status") == "ok" else
                             (r["status"] if r else "N/A"))
            L.append(f"| {method} ({PAPER_NAMES[method]}) | " + " | ".join(cells) + " |")
        L.append("")
    for st in data["sets"]:
        L += [f"## {st['title']}", "", f"Instances: {len(st['instances'])}; rows from {st['source']}.", "",
              "| method | runs | total return | return | dis cost | gap | latency (s) | notes |",
              "|---|---|---|---|---|---|---|---|"]
        for r in st["rows"]:
            if r["status"] != "ok":
                L.append(f"| {r['method']} | — | {r['status']} | | | | | {r.get('note', '')} |")
                continue
            lat = "—" if r.get("latency_s") is None else f"{r['latency_s']:.3g}"
            gap = _fmt(r.get("gap"), pct=True)
            n_gap = sum(1 for v in r.get("values", []) if v.get("gap") is not None)
            if gap != "—" and n_gap < r.get("runs", 0):
                gap += f" ({n_gap} of {r['runs']} runs have a reference)"
            L.append(f"| {r['method']} | {r.get('runs', '')} | {_fmt(r.get('total'))} | {_fmt(r.get('return'))} | "
                     f"{_fmt(r.get('dis'))} | {gap} | {lat} | {r.get('note', '')} |")
        L.append("")
        if st["set"] == "paper-table2" and out is not None:
            from learned.experiments import ceiling
            L += ceiling.markdown(Path(out))
    return "\n".join(L)


def csv_text(data) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["set", "env", "method", "status", "runs", "seeds", "metric", "mean", "std", "seed_std",
                "paper", "paper_std", "latency_s", "note"])
    for st in data["sets"]:
        for r in st["rows"]:
            for metric in ("total", "return", "dis", "gap"):
                s = r.get(metric) or {}
                p = PAPER.get(st["env"], {}).get(r["method"], {}).get(metric) if st["calibrated"] else None
                w.writerow([st["set"], st["env"], r["method"], r["status"], r.get("runs", ""),
                            " ".join(map(str, r.get("seeds", []))), metric, _num(s.get("mean")), _num(s.get("std")),
                            _num(s.get("seed_std")), "" if p is None else p[0],
                            "" if p is None or p[1] is None else p[1], _num(r.get("latency_s")), r.get("note", "")])
    return buf.getvalue()


def _num(x) -> str:
    return "" if x is None else f"{x:.6g}"


def _tex_escape(s: str) -> str:
    return re.sub(r"([&%$#_{}])", r"\\\1", s).replace("±", r"$\pm$").replace("−", "-").replace("×", r"$\times$")


def tex(data) -> str:
    out = []
    for st in data["sets"]:
        out += [f"% {st['title']}", r"\begin{tabular}{lrrrrr}", r"\hline",
                r"method & total return & return & dis cost & gap (\%) & latency (s) \\", r"\hline"]
        for r in st["rows"]:
            if r["status"] != "ok":
                out.append(f"{_tex_escape(r['method'])} & \\multicolumn{{5}}{{l}}{{{_tex_escape(r['status'])}}} \\\\")
                continue
            lat = "--" if r.get("latency_s") is None else f"{r['latency_s']:.3g}"
            cells = [_tex_escape(_fmt(r.get(k), pct=(k == "gap"))).replace("—", "--").replace(" %", "")
                     for k in ("total", "return", "dis", "gap")]
            out.append(f"{_tex_escape(r['method'])} & " + " & ".join(cells) + f" & {lat} \\\\")
        out += [r"\hline", r"\end{tabular}", ""]
    return "\n".join(out)


def write_outputs(data, out: Path) -> None:
    from mrta_opt.io import write_atomic
    write_atomic(out / "table2.json", json.dumps(data, indent=1, allow_nan=False))
    write_atomic(out / "table2.md", markdown(data, out) + "\n")
    write_atomic(out / "table2.csv", csv_text(data))
    write_atomic(out / "table2.tex", tex(data))


# ---------------------------------------------------------------- claims
def interval(diffs: Sequence[float], level: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high): the t interval of the mean of ``diffs``."""
    n = len(diffs)
    mean = float(statistics.fmean(diffs))
    if n < 2:
        return mean, -math.inf, math.inf
    from scipy.stats import t
    half = float(t.ppf(0.5 + level / 2, n - 1)) * statistics.stdev(diffs) / math.sqrt(n)
    return mean, mean - half, mean + half


def verdict(mean: float, low: float, high: float, paper_sign: int) -> tuple[str, str]:
    """The rule for a claim "X − Y has sign ``paper_sign``" from the mean difference and its
    95 % interval (the rule of claims.md): reproduced when the interval lies wholly on the
    paper's side of 0, refuted when wholly on the other side, inconclusive when it contains 0."""
    side = "the paper's sign" if mean * paper_sign > 0 else "the opposite sign" if mean != 0 else "no difference"
    if (low > 0 or high < 0) and mean * paper_sign > 0:
        return "reproduced", "95 % interval wholly on the paper's side of 0"
    if low > 0 or high < 0:
        return "refuted", "95 % interval wholly on the other side of 0"
    return "inconclusive", f"95 % interval contains 0 (mean difference: {side})"


def absolute_verdict(ours: float, paper: float) -> tuple[str, str]:
    """Reproduced within ±10 % of the paper's figure (the calibration's tolerance),
    inconclusive within ±25 %, refuted beyond."""
    err = ours / paper - 1.0
    if abs(err) <= 0.10:
        return "reproduced", f"{100 * err:+.1f} % from the paper's figure (within ±10 %)"
    if abs(err) <= 0.25:
        return "inconclusive", f"{100 * err:+.1f} % from the paper's figure (within ±25 %, beyond ±10 %)"
    return "refuted", f"{100 * err:+.1f} % from the paper's figure (beyond ±25 %)"


def paired_diffs(a: Sequence[Mapping[str, Any]], b: Sequence[Mapping[str, Any]], metric: str,
                 pair_seeds: bool = False) -> list[float]:
    """a − b over (seed, instance). ``pair_seeds`` (two learned rows: seeds are training seeds
    of the same queue): seed k with seed k on each instance. Otherwise the row with fewer
    seeds contributes its per-instance mean, paired with each run of the other on that
    instance (a baseline's solver seeds are no partner of a policy's training seeds)."""
    ia = {(v["seed"], v["instance"]): v[metric] for v in a}
    ib = {(v["seed"], v["instance"]): v[metric] for v in b}
    if pair_seeds and {k[0] for k in ia} & {k[0] for k in ib}:
        return [x - ib[k] for k, x in ia.items() if k in ib]
    ma, mb = defaultdict(list), defaultdict(list)
    for (_, inst), x in ia.items():
        ma[inst].append(x)
    for (_, inst), x in ib.items():
        mb[inst].append(x)
    if len({k[0] for k in ia}) >= len({k[0] for k in ib}):
        return [x - statistics.fmean(mb[inst]) for (_, inst), x in ia.items() if inst in mb]
    return [statistics.fmean(ma[inst]) - y for (_, inst), y in ib.items() if inst in ma]


def _ours(r: Mapping[str, Any], metric: str) -> str:
    st = r.get(metric) or {}
    seeds = r.get("seeds", [])
    return (f"{_fmt(st)} ({r.get('runs')} runs: {len(seeds)} seed{'s' if len(seeds) != 1 else ''} × "
            f"{r.get('instances')} instances)")


def compare_claim(data, claim: str, set_name: str, a: str, b: str, metric: str, paper_sign: int,
                  paper_text: str, *, equivalence: float | None = None) -> dict[str, Any]:
    """A claim "a − b has sign ``paper_sign``" (or, with ``equivalence``, "a matches b" within
    ± that share of b's mean). The independent unit is the seed (training seed of a learned
    arm, solver seed of GA / PSO): each seed's mean over the instances both rows ran is one
    value (:func:`learned.experiments.stats.per_seed_compare`); the 10 instances are a fixed set."""
    from learned.experiments import stats

    ra, rb = _find(data, set_name, a), _find(data, set_name, b)
    budget = data["budget"]
    missing = [x for x, r in ((a, ra), (b, rb)) if r is None or r.get("status") != "ok"]
    if missing:
        why = "; ".join(f"{x}: {(_find(data, set_name, x) or {}).get('status', 'absent')}" for x in missing)
        return {"claim": claim, "paper": paper_text, "ours": f"— (budget {budget})", "verdict": "not testable",
                "reason": f"no runs to compare ({why})"}
    assert ra is not None and rb is not None

    def rows(r: Mapping[str, Any]) -> list[tuple[int, str, float]]:
        return [(int(v["seed"]), str(v["instance"]), v[metric]) for v in r["values"] if v.get(metric) is not None]

    v, why, iv, (ma, mb) = stats.per_seed_compare(rows(ra), rows(rb), higher_is_better=paper_sign > 0,
                                                  equivalence=equivalence)
    if iv is None and v == stats.NOT_TESTABLE and "no common instances" in why:
        return {"claim": claim, "paper": paper_text, "ours": f"— (budget {budget})", "verdict": "not testable",
                "reason": "no common instances"}
    name = dict(METRICS)[metric]
    diff = "" if iv is None else (f"; {name} difference of seed means {iv.diff:+.1f} [{iv.lo:+.1f}, {iv.hi:+.1f}] "
                                  f"({'90' if equivalence is not None else '95'} % CI)")
    ours = (f"{a} {_ours(ra, metric)} vs {b} {_ours(rb, metric)}; seed means {a} "
            f"[{', '.join(f'{x:.1f}' for x in ma)}], {b} [{', '.join(f'{x:.1f}' for x in mb)}]{diff}; "
            f"budget {budget}")
    return {"claim": claim, "paper": paper_text, "ours": ours, "verdict": v, "reason": why}


def absolute_claim(data, claim: str, set_name: str, env: str, method: str, metric: str) -> dict[str, Any]:
    paper = PAPER[env][method][metric]
    paper_text = f"{paper[0]:g} ± {paper[1]:g}" if paper[1] is not None else f"{paper[0]:g}"
    r = _find(data, set_name, method)
    if r is None or r.get("status") != "ok":
        return {"claim": claim, "paper": paper_text, "ours": f"— (budget {data['budget']})", "verdict": "not testable",
                "reason": f"{method}: {(r or {}).get('status', 'absent')}"}
    v, why = absolute_verdict(r[metric]["mean"], paper[0])
    return {"claim": claim, "paper": paper_text, "ours": f"{_ours(r, metric)}; budget {data['budget']}",
            "verdict": v, "reason": why + " (on the instances calibrated so the baselines land within ±10 %)"}


def claim_rows(out_dir: str | Path) -> list[dict[str, Any]]:
    """claims.md rows from ``<out_dir>/table2.json``: keys claim, paper, ours, verdict, reason.
    Comparisons: per-seed means (:func:`compare_claim`), "matches" by equivalence;
    absolute figures by :func:`absolute_verdict`."""
    from mrta_opt.io import read_json
    data = read_json(Path(out_dir) / "table2.json")
    P = PAPER
    rows = []
    from learned.experiments.stats import EQUIVALENCE_MARGIN
    # the paper: "surpasses GA and matches PSO" (263.5 vs 261.0): an equivalence claim
    rows.append(compare_claim(
        data, f"Env A: three-layer matches pso in total return (Table 2; equivalence within "
              f"±{100 * EQUIVALENCE_MARGIN:.0f} %)", "paper-table2", "three-layer", "pso", "total", +1,
        f"{P['A']['three-layer']['total'][0]:g} vs {P['A']['pso']['total'][0]:g}", equivalence=EQUIVALENCE_MARGIN))
    for b in ("ga", "auction", "sac-flat"):
        rows.append(compare_claim(
            data, f"Env A: three-layer beats {b} in total return (Table 2)", "paper-table2", "three-layer", b,
            "total", +1, f"{P['A']['three-layer']['total'][0]:g} vs {P['A'][b]['total'][0]:g}"))
    for b in ("auction", "two-stage"):
        rows.append(compare_claim(
            data, f"Env B: three-layer beats {b} in total return (Table 2)", "paper-table2-dynamic", "three-layer",
            b, "total", +1, f"{P['B']['three-layer']['total'][0]:g} vs {P['B'][b]['total'][0]:g}"))
    rows.append(absolute_claim(data, "Env A: three-layer total return (Table 2: 263.5)", "paper-table2", "A",
                               "three-layer", "total"))
    rows.append(absolute_claim(data, "Env B: three-layer total return (Table 2: 484.7)", "paper-table2-dynamic",
                               "B", "three-layer", "total"))
    rows.append(compare_claim(
        data, "Env B: two-stage has a higher dis cost than three-layer (Table 2)", "paper-table2-dynamic",
        "two-stage", "three-layer", "dis", +1,
        f"{P['B']['two-stage']['dis'][0]:g} vs {P['B']['three-layer']['dis'][0]:g}"))
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", default="paper")
    ap.add_argument("--out", default=str(ROOT / "reports" / "paper"))
    ap.add_argument("--runs-dir", default=None)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--claims", action="store_true", help="print the claim rows as JSON")
    a = ap.parse_args(argv)
    import sys
    from mrta_opt.errors import InputError
    budget: Any = a.budget
    try:
        try:  # the experiment harness's named budgets (sizes, runs_dir), when present
            from learned.experiments.budget import get
        except ImportError:
            pass
        else:
            budget = get(a.budget)
        run(budget, a.out, a.jobs, runs_dir=a.runs_dir)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if a.claims:
        print(json.dumps(claim_rows(a.out), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
