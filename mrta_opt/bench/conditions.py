"""The conditions a sweep ran under, recorded in the store's ``sweeps`` table when ``mrta bench``
starts (machine, CPU, threads, Python, every installed package, executor and workers), and the
report's "Conditions" block, which reads them back.

A store written before sweeps were recorded has none: the block then says "not recorded"
for what only a sweep knows, and shows what every row still records (``runs.versions`` for the
solver packages, ``runs.host`` for the machine's name). Nothing is guessed from the machine
that writes the report.
"""

from __future__ import annotations

import os
import platform
import sys
from collections import defaultdict
from dataclasses import fields, is_dataclass
from importlib.metadata import distributions
from typing import Any, Iterable, Sequence

#: Environment variables that set the thread pools of numeric libraries.
THREAD_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS", "RAYON_NUM_THREADS")
#: Params fields that set a solver's own thread count.
THREAD_FIELDS = ("threads", "num_workers", "num_threads")
#: Packages shown in the Conditions block itself (every package goes in packages.csv).
KEY_PACKAGES = ("mrta-opt", "numpy", "highspy", "ortools", "pyvrp", "cvxpy", "torch")
NOT_RECORDED = "not recorded"


def cpu_model() -> str | None:
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.lower().startswith(("model name", "hardware", "cpu model")):
                    return line.split(":", 1)[1].strip() or None
    except OSError:
        pass
    return platform.processor() or None


def physical_cores() -> int | None:
    """Distinct (socket, core) pairs in /proc/cpuinfo; None where it does not say."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            text = f.read()
    except OSError:
        return None
    cores = set()
    for block in text.split("\n\n"):
        kv = dict(line.split(":", 1) for line in block.splitlines() if ":" in line)
        kv = {k.strip(): v.strip() for k, v in kv.items()}
        if "core id" in kv:
            cores.add((kv.get("physical id", "0"), kv["core id"]))
    return len(cores) or None


def machine() -> dict[str, Any]:
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    return {
        "node": platform.node(),
        "os": platform.platform(),
        "cpu_model": cpu_model(),
        "logical_cpus": os.cpu_count(),
        "physical_cores": physical_cores(),
        "usable_cpus": usable,
        "python": f"{platform.python_version()} ({platform.python_implementation()})",
        "thread_env": {k: os.environ[k] for k in THREAD_ENV if k in os.environ},
    }


def packages() -> dict[str, str]:
    """Every installed distribution -> version (read from metadata; nothing is imported)."""
    out = {}
    for d in distributions():
        name = (d.metadata["Name"] or "").strip()
        if name:
            out[name.lower()] = d.version
    return dict(sorted(out.items()))


def solver_threads(solvers: Iterable[Any], params: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Each solver's thread settings as it will run: its params defaults with the overrides."""
    from mrta_opt.solvers import registry

    out: dict[str, dict[str, Any]] = {}
    for s in solvers:
        name = s if isinstance(s, str) else getattr(s, "name", str(s))
        try:
            solver = registry.get(s) if isinstance(s, str) else s
        except Exception:  # a dynamic policy or an unloadable name: nothing to read
            continue
        ptype = getattr(solver, "params_type", None)
        if not (isinstance(ptype, type) and is_dataclass(ptype)):
            continue
        for f in fields(ptype):
            if f.name in THREAD_FIELDS:
                value = (params.get(name) or {}).get(f.name, f.default)
                out.setdefault(name, {})[f.name] = value
    return out


def sweep_conditions(jobs: Sequence[Any], executor: Any) -> dict[str, Any]:
    """What ``sweeps.conditions`` holds for a run of ``jobs`` on ``executor``."""
    solvers = {j.solver_name: j.solver for j in jobs}
    overrides = {j.solver_name: dict(j.params) for j in jobs if j.params}
    return {
        "argv": list(sys.argv),
        "executor": getattr(executor, "name", type(executor).__name__),
        "workers": getattr(executor, "workers", None),
        "jobs": len(jobs),
        "time_limits": sorted({float(j.time_limit) for j in jobs}),
        "seeds": sorted({int(j.seed) for j in jobs}),
        "solvers": sorted(solvers),
        "solver_threads": solver_threads([solvers[s] for s in sorted(solvers)], overrides),
        "machine": machine(),
        "packages": packages(),
        "code": _code(),
    }


def _code() -> dict[str, Any]:
    from mrta_opt.bench.provenance import code_version

    return code_version()


# ---------------------------------------------------------------- reading back
def sweeps_of(runs: Sequence[dict[str, Any]], sweeps: Sequence[dict[str, Any]]) -> dict[int, list[int]]:
    """sweep id -> ids of the runs it stored (rows created between its start and its end, or
    the next sweep's start when it was killed)."""
    ordered = sorted(sweeps, key=lambda s: s["started_at"])
    out: dict[int, list[int]] = defaultdict(list)
    for i, s in enumerate(ordered):
        end = s["finished_at"] or (ordered[i + 1]["started_at"] if i + 1 < len(ordered) else None)
        for r in runs:
            if r["created_at"] >= s["started_at"] and (end is None or r["created_at"] <= end):
                out[s["id"]].append(r["id"])
    return dict(out)


def _join(values: Iterable[str]) -> str:
    vs = sorted(set(values))
    return "; ".join(vs) if vs else NOT_RECORDED


def _grouped(pairs: Iterable[tuple[Any, str]], fmt) -> str:
    by: dict[Any, set] = defaultdict(set)
    for key, solver in pairs:
        by[key].add(solver)
    return "; ".join(f"{fmt(k)} ({', '.join(sorted(v))})" for k, v in sorted(by.items())) or "–"


def conditions_rows(
    runs: Sequence[dict[str, Any]], sweeps: Sequence[dict[str, Any]], sets: Sequence[str]
) -> tuple[list[str], list[list[str]]]:
    """The Conditions block: (condition, value) rows over ``runs``."""
    rows: list[list[str]] = []
    for name in sets:
        rs = [r for r in runs if r["instance_set"] == name]
        if not rs:
            continue
        rows.append(
            [
                f"time limit per solve or round (s), {name}",
                _grouped(((r["time_limit"], r["solver"]) for r in rs), lambda t: f"{t:g}"),
            ]
        )
        seeds: dict[tuple, set] = defaultdict(set)
        for r in rs:
            seeds[(r["kind"], r["instance_sha256"], r["solver"], str(r["params"]), r["time_limit"])].add(r["seed"])
        rows.append([f"seeds per job, {name}", _grouped(((len(v), k[2]) for k, v in seeds.items()), str)])
    rows.append(["code (runs.code_commit)", code_versions(runs)])
    ckpts = checkpoints(runs)
    if ckpts:
        rows.append(["checkpoints (runs.checkpoint_sha256)", ckpts])
    covering = sweeps_of(runs, sweeps)
    used = [s for s in sweeps if s["id"] in covering]
    n_cov = sum(len(v) for v in covering.values())
    rows.append(
        [
            "runs with recorded conditions",
            f"{n_cov} of {len(runs)} ({len(used)} sweep(s))"
            if used
            else f"0 of {len(runs)}: this store predates run metadata; " + NOT_RECORDED,
        ]
    )
    cond = [s["conditions"] for s in used]
    mach = [c.get("machine") or {} for c in cond]
    rows.append(["executor, workers", _join(f"{c.get('executor')}, {c.get('workers')} workers" for c in cond)])
    hosts = {str(r["host"]).rsplit(":", 1)[0] for r in runs if r.get("host")}
    rows.append(["host (runs.host)", ", ".join(sorted(hosts)) or NOT_RECORDED])
    rows.append(["CPU model", _join(str(m.get("cpu_model")) for m in mach)])
    rows.append(
        [
            "cores (logical / physical / usable)",
            _join(f"{m.get('logical_cpus')} / {m.get('physical_cores') or '?'} / {m.get('usable_cpus')}" for m in mach),
        ]
    )
    rows.append(
        [
            "thread environment",
            _join(
                ", ".join(f"{k}={v}" for k, v in sorted(m.get("thread_env", {}).items())) or "no thread variable set"
                for m in mach
            ),
        ]
    )
    rows.append(
        [
            "solver threads",
            _join(
                "; ".join(
                    f"{s}: " + ", ".join(f"{k}={'library default' if v is None else v}" for k, v in t.items())
                    for s, t in sorted((c.get("solver_threads") or {}).items())
                )
                or "no solver with a thread setting"
                for c in cond
            ),
        ]
    )
    rows.append(["OS", _join(str(m.get("os")) for m in mach)])
    rows.append(["Python", _join(str(m.get("python")) for m in mach)])
    for pkg, version in package_versions(runs, sweeps).items():
        if pkg in KEY_PACKAGES:
            rows.append([pkg, version])
    return ["condition", "value"], rows


def code_versions(runs: Sequence[dict[str, Any]]) -> str:
    """The code versions that made ``runs``, most runs first: ``abc1234567 (50 runs); unknown
    (made before code versions were recorded) (10 runs)``."""
    from collections import Counter

    from mrta_opt.bench.provenance import describe

    c = Counter(describe(r.get("code_commit"), r.get("code_dirty"), r.get("code_tree")) for r in runs)
    return "; ".join(f"{k} ({v} run{'s' * (v != 1)})" for k, v in c.most_common()) or NOT_RECORDED


def checkpoints(runs: Sequence[dict[str, Any]]) -> str:
    """``solver: sha256 1a2b3c4d5e6f (n runs)`` for the runs that loaded a checkpoint."""
    by: dict[tuple[str, str], int] = defaultdict(int)
    for r in runs:
        if r.get("checkpoint_sha256"):
            by[(r["solver"], r["checkpoint_sha256"][:12])] += 1
    return "; ".join(f"{s}: sha256 {h} ({n} runs)" for (s, h), n in sorted(by.items()))


def package_versions(runs: Sequence[dict[str, Any]], sweeps: Sequence[dict[str, Any]]) -> dict[str, str]:
    """package -> version(s) over the runs (``runs.versions``) and the sweeps that stored them;
    the key packages always appear, as "not recorded" where nothing says."""
    seen: dict[str, set] = defaultdict(set)
    for r in runs:
        for pkg, v in (r.get("versions") or {}).items():
            seen[pkg.lower()].add(str(v) if v is not None else "not installed")
    covering = sweeps_of(runs, sweeps)
    for s in sweeps:
        if s["id"] in covering:
            for pkg, v in (s["conditions"].get("packages") or {}).items():
                seen[pkg.lower()].add(str(v))
    out = {p: _join(seen[p]) if p in seen else NOT_RECORDED for p in KEY_PACKAGES}
    out.update({p: _join(v) for p, v in sorted(seen.items()) if p not in out})
    return out
