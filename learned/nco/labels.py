"""Behaviour-cloning labels for ``nco``: near-optimal plans of training-like instances.

``python -m learned.nco.labels make --out labels/ --count 10000 --workers 2`` solves label
``i = 0 .. count-1`` (those not yet in ``labels/labels.jsonl``) with the teacher and appends one
JSON line per instance; ``stats labels/`` summarises a label folder, ``export labels/ FILE.jsonl.gz``
writes the records sorted by seed, gzipped byte-reproducibly (the committed form).
:func:`load_labels` regenerates each instance, checks its plan and yields ``(Instance, routes,
record)``. This module never imports torch (nor does anything it imports), so labels are made in
a torch-free process.

**Instances.** Label ``i`` is drawn like a training step of the ``nco`` trainer
(``learned/nco/train.py`` ``draw`` under ``learned/configs/nco/nco.toml``, see :data:`DRAW`): a family
uniformly from the four training families, ``n`` uniform in 20..100, ``m = clip(round(n / r),
4, 20)`` with ``r ~ U(2.5, 8)``, ``K`` from ``(3, 3, 3, 3, 2, 1)``, closed routes with probability
0.15 and a dynamic round's residual look (about a third of the robots deployed: activation cost 0,
capacity scaled by ``U(0.2, 1)``, rounded to 2 decimals) with probability 0.2. The draw depends
only on ``i`` (``default_rng(SeedSequence([crc32("nco-labels"), i]))``), and the record holds
everything that rebuilds the instance: ``generate(family, n=, m=, k=, seed=)`` then ``options``.

**Seeds (the disjointness rule).** Label ``i`` has generator seed ``LABEL_SEED0 + i`` with
``LABEL_SEED0 = 500_000`` and ``i < MAX_LABELS = 500_000``, i.e. seeds in ``[5e5, 1e6)``:

- committed instance sets use seeds 0-9, held-out evaluation seeds ``0..count-1`` (a handful),
  the ``nco`` validation set seeds ``100 .. 100 + validation_seeds - 1`` (at most 199);
- both trainers draw seeds ``>= 10**6`` (``learned.nco.train.TRAIN_SEED0``,
  ``learned.three_layer.episodes.TRAIN_SEED_BASE``). Seeds from ``10**9`` up would not be safe: ``nco``
  training seeds are ``10**6 + (seed * 10**7 + step) * max_batch + j``, which reach 10**9 for
  config ``seed = 2`` already.

**Teacher.** PyVRP with a deterministic iteration budget (``--iterations``, default 1000 ≈ 1-2 s
on an idle core for n = 50-100) under a wall-clock cap (``--time-limit``): a record whose search
ran its whole budget has ``source = "pyvrp@1000it"`` and is bit-reproducible; one stopped by the
cap has ``source = "pyvrp@<cap>s"`` (machine-dependent). Instances with ``n <= --exact-max-n``
(default 20) are then given to ``milp`` (warm-started from PyVRP's plan, ``--exact-limit`` s, one
HiGHS thread); a proven optimum replaces the plan, ``source = "milp-optimal"``.

**Records** (one JSON object a line, ``labels.jsonl``): ``seed, family, n, m, k, options``
(``return_to_start``; ``residual``: ``{"robots": [...], "left": [...]}`` where present),
``routes`` (task indices per robot, all ``m`` robots), ``objective`` (recomputed by the evaluator
in the parent process), ``source``, ``iterations`` (PyVRP's), ``time`` (teacher seconds) and
``at`` (Unix time written). ``meta.json`` holds the format tag, the draw and each session's start
and settings. Appends are whole lines (write, flush, fsync per record) by the parent alone; a
resumed run drops a cut-off last line and solves only the missing labels. Workers are
single-threaded processes that die with their parent.
"""

from __future__ import annotations

import argparse
import dataclasses
import fcntl
import gzip
import json
import math
import os
import sys
import time
import zlib
from collections import Counter, defaultdict
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

from mrta_opt.errors import InputError
from mrta_opt.instance import Instance

FORMAT = "nco-labels/1"
LABELS = "labels.jsonl"
META = "meta.json"
LOCK = ".lock"
#: generator seed of label i: LABEL_SEED0 + i (see the module docstring for why this range)
LABEL_SEED0 = 500_000
MAX_LABELS = 500_000
#: the draw's stream tag (crc32: stable across runs and machines)
STREAM = zlib.crc32(b"nco-labels")
#: task-count bins of ``stats``
N_BINS = (20, 40, 60, 80, 101)


@dataclass(frozen=True)
class Draw:
    """What label instances look like: ``learned/configs/nco/nco.toml``'s training draw (tested)."""

    families: tuple[str, ...] = ("paper-static", "uniform", "clustered", "limited-robots")
    n_tasks: tuple[int, int] = (20, 100)
    n_robots: tuple[int, int] = (4, 20)
    k_values: tuple[int, ...] = (3, 3, 3, 3, 2, 1)
    closed_share: float = 0.15
    residual_share: float = 0.2

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}


DRAW = Draw()


@dataclass(frozen=True)
class Teacher:
    """How a label is solved (see the module docstring)."""

    iterations: int = 1000
    time_limit: float = 60.0
    exact_max_n: int = 20
    exact_limit: float = 2.0

    def __post_init__(self) -> None:
        for name, lo in (("iterations", 1), ("exact_max_n", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise InputError(f"--{name.replace('_', '-')}", f"expected an integer >= {lo}, got {v!r}")
        for name in ("time_limit", "exact_limit"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not 0 < v <= 86_400:
                raise InputError(f"--{name.replace('_', '-')}", f"expected seconds in (0, 86400], got {v!r}")


def label_seed(index: int) -> int:
    """The generator seed of label ``index``."""
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < MAX_LABELS:
        raise InputError("index", f"expected an integer in [0, {MAX_LABELS}), got {index!r}")
    return LABEL_SEED0 + index


def spec(index: int, draw: Draw = DRAW) -> dict[str, Any]:
    """The instance of label ``index``: ``{seed, family, n, m, k, options}`` (deterministic)."""
    seed = label_seed(index)
    rng = np.random.default_rng(np.random.SeedSequence([STREAM, index]))
    family = draw.families[int(rng.integers(len(draw.families)))]
    n = int(rng.integers(draw.n_tasks[0], draw.n_tasks[1] + 1))
    ratio = float(rng.uniform(2.5, 8.0))
    m = int(np.clip(round(n / ratio), draw.n_robots[0], draw.n_robots[1]))
    k = int(draw.k_values[int(rng.integers(len(draw.k_values)))])
    options: dict[str, Any] = {"return_to_start": bool(rng.random() < draw.closed_share)}
    if rng.random() < draw.residual_share:
        dep = rng.random(m) < 0.35
        left = np.round(rng.uniform(0.2, 1.0, size=m), 2)
        robots = [int(i) for i in np.flatnonzero(dep)]
        if robots:
            options["residual"] = {"robots": robots, "left": [float(left[i]) for i in robots]}
    return {"seed": seed, "family": family, "n": n, "m": m, "k": k, "options": options}


def instance_of(record: dict[str, Any]) -> Instance:
    """Rebuild a label's instance from its record (or :func:`spec`)."""
    from mrta_opt.generate import generate

    inst = generate(record["family"], n=record["n"], m=record["m"], k=record["k"], seed=record["seed"])
    opts = record.get("options") or {}
    if opts.get("return_to_start"):
        inst = inst.replace(return_to_start=True)
    res = opts.get("residual")
    if res:
        robots = np.asarray(res["robots"], dtype=np.intp)
        left = np.ones(inst.m)
        left[robots] = np.asarray(res["left"], dtype=float)
        cost = inst.activation_cost.copy()
        cost[robots] = 0.0
        inst = inst.replace(activation_cost=cost, capacity=inst.capacity * left[:, None])
    return inst


def deployed(record: dict[str, Any]) -> np.ndarray:
    """The deployed flag per robot (1.0 for a residual round's deployed robots), as the
    ``nco`` features take it."""
    flag = np.zeros(int(record["m"]))
    res = (record.get("options") or {}).get("residual")
    if res:
        flag[np.asarray(res["robots"], dtype=np.intp)] = 1.0
    return flag


# --- the teacher (runs in a worker process) --------------------------------------------------------


def _init_worker(parent_pid: int) -> None:
    from mrta_opt.bench.worker import watch_parent

    watch_parent(parent_pid)


def solve_label(sp: dict[str, Any], teacher: Teacher) -> dict[str, Any]:
    """Solve one label's instance; returns ``{routes, source, iterations, time}``."""
    from mrta_opt.solvers.run import solve

    inst = instance_of(sp)
    t0 = time.perf_counter()
    sol, res = solve(
        "pyvrp", inst, time_limit=teacher.time_limit, seed=0, params={"max_iterations": teacher.iterations}
    )
    its = int(res.info.get("iterations", 0))
    routes = _index_routes(inst, sol.routes)
    # PyVRP counts the stopping call as an iteration: a full budget reads iterations + 1 or so
    source = f"pyvrp@{teacher.iterations}it" if its >= teacher.iterations else f"pyvrp@{teacher.time_limit:g}s"
    if inst.n <= teacher.exact_max_n:
        ex, _ = solve("milp", inst, time_limit=teacher.exact_limit, seed=0, params={"threads": 1}, initial=routes)
        if ex.optimal and ex.feasible:
            routes, source = _index_routes(inst, ex.routes), "milp-optimal"
    return {"routes": routes, "source": source, "iterations": its, "time": round(time.perf_counter() - t0, 3)}


def _index_routes(inst: Instance, named: Mapping[str, Sequence[str]]) -> list[list[int]]:
    return [[inst.task_index(t) for t in named.get(rid, [])] for rid in inst.robot_ids]


# --- the label folder ---------------------------------------------------------------------------


def read_records(path: Path, *, repair: bool = False) -> list[dict[str, Any]]:
    """The records of a ``labels.jsonl`` (or ``.jsonl.gz``). A last line without its newline
    (a run cut off mid-write) is dropped, and with ``repair`` cut off the file; any other bad
    line is an InputError naming it."""
    if not path.is_file():
        return []
    data = gzip.decompress(path.read_bytes()) if path.suffix == ".gz" else path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end < len(data) and repair:
        os.truncate(path, end)
    out = []
    for no, line in enumerate(data[:end].splitlines(), 1):
        try:
            rec = json.loads(line)
            if not isinstance(rec, dict) or not isinstance(rec.get("seed"), int):
                raise ValueError("not a record")
        except ValueError as exc:
            raise InputError(f"{path}:{no}", f"not a label record ({exc})") from None
        out.append(rec)
    return out


def _append(fh: Any, rec: dict[str, Any]) -> None:
    fh.write(json.dumps(rec, separators=(",", ":"), allow_nan=False) + "\n")
    fh.flush()
    os.fsync(fh.fileno())


def _lock(out: Path) -> Any:
    fh = (out / LOCK).open("a")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise InputError("--out", f"another 'labels make' is writing {out}") from None
    return fh


def _meta(out: Path, teacher: Teacher, workers: int, count: int) -> None:
    from mrta_opt.io import read_json, write_json

    path = out / META
    meta: Any = (
        read_json(path)
        if path.is_file()
        else {"format": FORMAT, "draw": DRAW.to_dict(), "label_seed0": LABEL_SEED0, "sessions": []}
    )
    if not isinstance(meta, dict) or not isinstance(meta.get("sessions"), list):
        raise InputError(str(path), "expected a label folder's meta.json (an object with 'sessions')")
    if meta.get("format") != FORMAT:
        raise InputError(f"{path}.format", f"expected {FORMAT!r}, got {meta.get('format')!r}")
    if meta.get("draw") != DRAW.to_dict() or meta.get("label_seed0") != LABEL_SEED0:
        raise InputError(f"{path}.draw", "written with another draw; use a new --out folder")
    meta["sessions"].append(
        {
            "started": round(time.time(), 1),
            "pid": os.getpid(),
            "workers": workers,
            "count": count,
            "teacher": dataclasses.asdict(teacher),
        }
    )
    write_json(path, meta)


def make(
    out: str | Path, count: int, *, workers: int = 1, teacher: Teacher = Teacher(), log: Any = print
) -> dict[str, Any]:
    """Make labels ``0 .. count-1`` in ``out`` (those missing); returns ``{written, skipped, failed}``."""
    out = Path(out)
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= MAX_LABELS:
        raise InputError("--count", f"expected an integer in [1, {MAX_LABELS}], got {count!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 256:
        raise InputError("--workers", f"expected an integer in [1, 256], got {workers!r}")
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{out} is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        have = {r["seed"] for r in read_records(out / LABELS, repair=True)}
        _meta(out, teacher, workers, count)
        todo = [i for i in range(count) if label_seed(i) not in have]
        log(f"labels: {len(have)} present, {len(todo)} to make in {out} ({workers} worker(s))", flush=True)
        stats = {"written": 0, "skipped": count - len(todo), "failed": 0}
        if todo:
            _run(out, todo, workers, teacher, stats, log)
        return stats
    finally:
        lock.close()


def _run(out: Path, todo: list[int], workers: int, teacher: Teacher, stats: dict[str, int], log: Any) -> None:
    import multiprocessing

    from mrta_opt.evaluator import evaluate_indices

    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # the spawned workers inherit it before numpy loads
    t0 = time.time()
    pending: dict[Future, dict[str, Any]] = {}
    queue = iter(todo)
    with (
        ProcessPoolExecutor(
            workers, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker, initargs=(os.getpid(),)
        ) as pool,
        (out / LABELS).open("a", encoding="utf-8") as fh,
    ):
        try:
            while True:
                while len(pending) < 2 * workers:
                    i = next(queue, None)
                    if i is None:
                        break
                    sp = spec(i)
                    pending[pool.submit(solve_label, sp, teacher)] = sp
                if not pending:
                    break
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    sp = pending.pop(fut)
                    try:
                        got = fut.result()
                        inst = instance_of(sp)
                        ev = evaluate_indices(inst, got["routes"])
                        if not ev.feasible:
                            raise InputError("routes", f"infeasible plan: {ev.violations[0].message}")
                    except Exception as exc:  # one bad instance must not end a night's run
                        stats["failed"] += 1
                        log(
                            f"labels: seed {sp['seed']} failed: {type(exc).__name__}: {exc}",
                            file=sys.stderr,
                            flush=True,
                        )
                        continue
                    _append(
                        fh,
                        {
                            **sp,
                            "routes": got["routes"],
                            "objective": ev.objective,
                            "source": got["source"],
                            "iterations": got["iterations"],
                            "time": got["time"],
                            "at": round(time.time(), 1),
                        },
                    )
                    stats["written"] += 1
                    if stats["written"] % 10 == 0:
                        rate = stats["written"] / max(1e-9, time.time() - t0) * 3600
                        log(f"labels: {stats['written']}/{len(todo)} written, {rate:.0f}/h", flush=True)
        except BaseException:
            for fut in pending:
                fut.cancel()
            raise


# --- reading labels -----------------------------------------------------------------------------


def _records_of(path: str | Path) -> list[dict[str, Any]]:
    p = Path(path)
    if p.is_dir():
        p = p / LABELS
    if not p.is_file():
        raise InputError(str(path), "no labels here (expected a label folder, .jsonl or .jsonl.gz)")
    return read_records(p)


def load_labels(path: str | Path) -> Iterator[tuple[Instance, list[list[int]], dict[str, Any]]]:
    """``(Instance, routes, record)`` per label of a folder, ``.jsonl`` or ``.jsonl.gz``: the instance
    regenerated from the record, the plan checked feasible and scoring the recorded objective
    (InputError naming the seed otherwise)."""
    from mrta_opt.evaluator import evaluate_indices
    from mrta_opt.tolerances import RECHECK_TOL, close

    for rec in _records_of(path):
        where = f"{path}: seed {rec.get('seed')}"
        try:
            inst = instance_of(rec)
            routes = [[int(t) for t in r] for r in rec["routes"]]
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(where, f"malformed record ({exc})") from None
        if len(routes) != inst.m:
            raise InputError(f"{where}.routes", f"expected {inst.m} routes, got {len(routes)}")
        ev = evaluate_indices(inst, routes)
        if not ev.feasible:
            raise InputError(f"{where}.routes", ev.violations[0].message)
        if not close(ev.objective, float(rec["objective"]), RECHECK_TOL):
            raise InputError(f"{where}.objective", f"recorded {rec['objective']}, the evaluator gives {ev.objective}")
        yield inst, routes, rec


def stats(path: str | Path) -> str:
    """Counts by family / size / K / source, mean objective, throughput."""
    recs = _records_of(path)
    lines = [f"{len(recs)} labels in {path}"]
    if not recs:
        return "\n".join(lines)

    def table(title: str, key: Any) -> None:
        groups: dict[Any, list[dict[str, Any]]] = defaultdict(list)
        for r in recs:
            groups[key(r)].append(r)
        lines.append(f"by {title}:")
        for g in sorted(groups):
            rs = groups[g]
            lines.append(
                f"  {g!s:<18} {len(rs):>7}  mean objective {sum(r['objective'] for r in rs) / len(rs):9.2f}"
                f"  mean time {sum(r['time'] for r in rs) / len(rs):6.2f} s"
            )

    def nbin(r: dict[str, Any]) -> str:
        lo = max(b for b in N_BINS if b <= r["n"]) if r["n"] >= N_BINS[0] else 0
        hi = min((b for b in N_BINS if b > r["n"]), default=r["n"] + 1)
        return f"n {lo:>3}-{hi - 1:<3}"

    table("family", lambda r: r["family"])
    table("size", nbin)
    table("K", lambda r: f"k {r['k']}")
    table("source", lambda r: r["source"])
    kinds = Counter(
        ("closed" if r["options"].get("return_to_start") else "open")
        + (" residual" if r["options"].get("residual") else "")
        for r in recs
    )
    lines.append("route kinds: " + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())))
    teacher_s = sum(r["time"] for r in recs)
    lines.append(
        f"teacher time: {teacher_s / 3600:.2f} h in all, {teacher_s / len(recs):.2f} s per label "
        f"({3600 * len(recs) / max(teacher_s, 1e-9):.0f} per worker-hour)"
    )
    meta_path = (Path(path) / META) if Path(path).is_dir() else None
    if meta_path is not None and meta_path.is_file():
        from mrta_opt.io import read_json

        meta = read_json(meta_path)
        sessions = meta.get("sessions", []) if isinstance(meta, dict) else []
        starts = [s["started"] for s in sessions] + [math.inf]
        for j, s in enumerate(sessions):
            ats = [r["at"] for r in recs if starts[j] <= r.get("at", -1) < starts[j + 1]]
            if ats:
                hours = max(max(ats) - s["started"], 1e-9) / 3600
                lines.append(
                    f"session {j + 1} ({s['workers']} worker(s), started "
                    f"{time.strftime('%Y-%m-%d %H:%M', time.gmtime(s['started']))} UTC): {len(ats)} labels,"
                    f" {len(ats) / hours:.0f} per hour"
                )
    return "\n".join(lines)


def export(paths: str | Path | Sequence[str | Path], dest: str | Path) -> int:
    """Write the records of ``paths`` (label folders, ``.jsonl`` or ``.jsonl.gz``; a seed in several:
    the first path's record) sorted by seed as gzipped JSONL with no timestamp in the gzip header
    (same records, same bytes); returns the count. ``dest`` may be one of ``paths`` (it is read
    first): that is how a committed label file grows."""
    from mrta_opt.io import write_atomic

    seen: dict[int, dict[str, Any]] = {}
    for path in [paths] if isinstance(paths, (str, Path)) else paths:
        for rec in _records_of(path):
            seen.setdefault(rec["seed"], rec)
    text = "".join(json.dumps(seen[s], separators=(",", ":"), allow_nan=False) + "\n" for s in sorted(seen))
    write_atomic(dest, gzip.compress(text.encode("utf-8"), compresslevel=9, mtime=0))
    return len(seen)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m learned.nco.labels", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="action", required=True)
    mk = sub.add_parser("make", help="make the missing labels 0..count-1 (resumable)")
    mk.add_argument("--out", required=True, help="label folder (labels.jsonl, meta.json)")
    mk.add_argument("--count", type=int, required=True, help="labels 0..count-1 in all")
    mk.add_argument("--workers", type=int, default=1, help="teacher processes (single-threaded each)")
    d = Teacher()
    mk.add_argument("--iterations", type=int, default=d.iterations, help="PyVRP's iteration budget (deterministic)")
    mk.add_argument("--time-limit", type=float, default=d.time_limit, help="PyVRP's wall-clock cap, seconds")
    mk.add_argument("--exact-max-n", type=int, default=d.exact_max_n, help="try milp on n <= this (0: never)")
    mk.add_argument("--exact-limit", type=float, default=d.exact_limit, help="milp's time limit, seconds")
    st = sub.add_parser("stats", help="counts by family/size/source, mean objective, labels per hour")
    st.add_argument("path")
    ex = sub.add_parser("export", help="sorted, gzipped JSONL of label folders/files (the committed form)")
    ex.add_argument("path", nargs="+", help="label folders, .jsonl or .jsonl.gz files, then the destination")
    args = ap.parse_args(argv)
    try:
        if args.action == "make":
            teacher = Teacher(
                iterations=args.iterations,
                time_limit=args.time_limit,
                exact_max_n=args.exact_max_n,
                exact_limit=args.exact_limit,
            )
            res = make(args.out, args.count, workers=args.workers, teacher=teacher)
            print(f"labels: {res['written']} written, {res['skipped']} already present, {res['failed']} failed")
            return 1 if res["failed"] else 0
        if args.action == "stats":
            print(stats(args.path))
            return 0
        if len(args.path) < 2:
            raise InputError("export", "expected one or more sources, then the destination .jsonl.gz")
        *srcs, dest = args.path
        print(f"labels: {export(srcs, dest)} records -> {dest}")
        return 0
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("labels: interrupted (the written lines are complete; run again to resume)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
