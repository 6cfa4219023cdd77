"""The training queue of the paper's experiments: one :class:`Run` = (experiment, arm, seed,
trainer config), trained in ``<runs_dir>/<experiment>/<arm>/seed<k>/`` and evaluated on
held-out instances along the way.

A run trains in chunks of ``eval_every`` episodes, each chunk a resume of the one before (the
trainers' resume state holds optimisers, replay buffers and RNG states, so chunking does not
change the run), and after every chunk (and at episode 0) evaluates its checkpoint
(:mod:`paper.heldout`) into ``curve.csv``: one row per (episode, variant).
Resumable and skip-if-done: ``run.json``'s ``episodes_done`` and the rows already in
``curve.csv`` say what is left. ``--jobs N`` runs N runs at once in spawned processes, each
with one torch thread; a run whose ``init`` names another run (few-shot fine-tuning) waits
for that run to finish.

Trainers: ``three-layer`` through :func:`learned.three_layer.train.train` (so ``init`` can warm-start its
networks), every other method through its ``mrta_opt.trainers`` entry point with the run's
``config.toml`` (what ``mrta train --config`` would do).
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import importlib.resources
import io
import json
import math
import multiprocessing
import os
import shutil
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from mrta_opt.bench.worker import watch_parent
from mrta_opt.io import write_atomic
from paper import heldout
from paper.budget import Budget

#: The base configs: package data of ``learned`` (learned/configs/<method>/*.toml), wherever it is installed.
CONFIGS = Path(str(importlib.resources.files("learned") / "configs"))


def base_config_path(name: str) -> Path:
    """``name`` (e.g. ``paper-static.toml``) in its method's folder under :data:`CONFIGS`."""
    hits = sorted(CONFIGS.glob(f"*/{name}"))
    if len(hits) != 1:
        raise KeyError(f"{len(hits)} base configs named {name} under {CONFIGS}")
    return hits[0]


#: (method, env) -> the base config every run of that method starts from.
BASE_CONFIGS = {
    ("three-layer", "static"): "paper-static.toml",
    ("three-layer", "dynamic"): "paper-dynamic.toml",
    ("sac-flat", "static"): "sac-flat.toml",
    ("sac-flat", "dynamic"): "sac-flat-dynamic.toml",
    ("two-stage", "static"): "two-stage.toml",
    ("two-stage", "dynamic"): "two-stage-dynamic.toml",
}
#: Trainers not (yet) in the installed entry points.
FALLBACK_TRAINERS = {"sac-flat": "learned.sac_flat.train:cli_train"}
#: Methods trained by another method's trainer (two-stage is a configuration of the three-layer
#: machinery: learned/two_stage/__init__.py).
TRAINER_OF = {"two-stage": "three-layer"}


def trainer_of(method: str) -> str:
    return TRAINER_OF.get(method, method)


CURVE_COLUMNS = ("episode", "variant", "instances", *heldout.METRICS, "train_wall_s", "eval_s")


@dataclass(frozen=True)
class Run:
    experiment: str
    arm: str
    seed: int
    method: str
    env: str
    #: Trainer config fields (episodes, family, seed, ... included).
    config: Mapping[str, Any]
    #: Held-out family and sizes the curve is evaluated on (default: the training family's).
    eval_family: str
    eval_sizes: tuple[int, int] | None
    eval_count: int
    eval_every: int
    #: Sequence layers evaluated at each curve point (three-layer only; others: "default").
    variants: tuple[str, ...] = ("default",)
    #: Key of the run whose final checkpoint warm-starts this one (few-shot fine-tuning).
    init: str | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)
    #: Evaluate the checkpoint at episode 0 too (untrained, or the init run's networks).
    zero_point: bool = True

    @property
    def key(self) -> str:
        return f"{self.experiment}/{self.arm}/seed{self.seed}"

    @property
    def episodes(self) -> int:
        return int(self.config["episodes"])

    def out(self, runs_dir: str | Path) -> Path:
        return Path(runs_dir) / self.experiment / self.arm / f"seed{self.seed}"


def read_base(method: str, env: str) -> dict[str, Any]:
    from learned.three_layer.config import read_toml

    name = BASE_CONFIGS.get((method, env))
    if name is None:
        raise KeyError(f"no base config for method {method!r} in env {env!r}")
    return read_toml(base_config_path(name))


def make_run(
    budget: Budget,
    experiment: str,
    arm: str,
    seed: int,
    *,
    method: str = "three-layer",
    env: str = "static",
    family: str,
    changes: Mapping[str, Any] | None = None,
    episodes: int | None = None,
    eval_family: str | None = None,
    variants: Sequence[str] = ("default",),
    init: str | None = None,
    meta: Mapping[str, Any] | None = None,
    zero_point: bool | None = None,
) -> Run:
    """A run of ``method`` on ``family`` from its base config, sized by ``budget``; ``changes``
    are the arm's own config fields (e.g. ``global_layer = false``)."""
    from learned.three_layer.config import TrainConfig
    from mrta_opt.generate import FAMILIES

    base = read_base(method, env)
    episodes = budget.episodes_of(experiment) if episodes is None else episodes
    every = budget.eval_every(episodes)
    n, m = budget.sizes.get(family, (FAMILIES[family].n, FAMILIES[family].m))
    cfg: dict[str, Any] = {
        **base,
        "family": family,
        "n_tasks": [n, n],
        "n_robots": [m, m],
        "k": FAMILIES[family].k,
        "episodes": episodes,
        "seed": seed,
        "eval_every": 0,
        "checkpoint_every": every,
    }
    if "n_max" in base:  # the flat SAC's state holds at most n_max tasks x m_max robots
        cfg["n_max"], cfg["m_max"] = n, m
    three_layer = trainer_of(method) == "three-layer"
    known = set(TrainConfig.__dataclass_fields__) if three_layer else set(base)
    cfg.update({k: v for k, v in budget.overrides.items() if k in known})
    cfg.update(changes or {})
    if three_layer:
        cfg["threads"] = 1
    ef = eval_family or family
    dynamic = env == "dynamic"
    return Run(
        experiment=experiment,
        arm=arm,
        seed=seed,
        method=method,
        env=env,
        config=cfg,
        eval_family=ef,
        eval_sizes=tuple(budget.sizes[ef]) if ef in budget.sizes else None,
        eval_count=budget.eval_instances_dynamic if dynamic else budget.eval_instances,
        eval_every=every,
        variants=tuple(variants),
        init=init,
        meta=dict(meta or {}),
        zero_point=budget.zero_point if zero_point is None else zero_point,
    )


# ------------------------------------------------------------------------------- files
def to_toml(data: Mapping[str, Any]) -> str:
    """Flat TOML (scalars and lists of scalars) of a config dict."""

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"non-finite value {v!r}")
            return repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise ValueError(f"cannot write {type(v).__name__} to TOML")

    return "".join(f"{k} = {value(v)}\n" for k, v in data.items())


def read_rows(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        return []
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def write_rows(path: Path, columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: fmt(r.get(c, "")) for c in columns})
    write_atomic(path, buf.getvalue())


def fmt(v: Any) -> Any:
    """CSV cell: floats to 6 significant digits (what every table and claim then reads)."""
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return v


def episodes_done(out: Path) -> int:
    try:
        return int(json.loads((out / "run.json").read_text(encoding="utf-8"))["episodes_done"])
    except (OSError, ValueError, KeyError, TypeError):
        return 0


def is_done(run: Run, runs_dir: str | Path) -> bool:
    out = run.out(runs_dir)
    if episodes_done(out) < run.episodes:
        return False
    have = {(int(r["episode"]), r["variant"]) for r in read_rows(out / "curve.csv")}
    return all((run.episodes, v) in have for v in run.variants)


def _train_wall(out: Path) -> float:
    try:
        return float(json.loads((out / "run.json").read_text(encoding="utf-8")).get("wall_s", 0.0))
    except (OSError, ValueError, TypeError):
        return 0.0


# ------------------------------------------------------------------------------ training
def _trainer(method: str) -> Callable[..., str]:
    from importlib import import_module
    from importlib.metadata import entry_points

    found = {ep.name: ep for ep in entry_points(group="mrta_opt.trainers")}
    if method in found:
        return found[method].load()
    if method in FALLBACK_TRAINERS:
        mod, _, attr = FALLBACK_TRAINERS[method].partition(":")
        return getattr(import_module(mod), attr)
    raise KeyError(f"no trainer for method {method!r}")


def _train_to(run: Run, out: Path, episodes: int, init: Path | None) -> None:
    cfg = {**run.config, "episodes": episodes}
    if trainer_of(run.method) == "three-layer":
        from learned.three_layer.config import TrainConfig
        from learned.three_layer.train import train

        tc = TrainConfig.from_dict({k: v for k, v in cfg.items() if k != "method"}, source=f"{run.key}:config")
        kwargs: dict[str, Any] = {"init": init} if init is not None else {}
        train(tc, out, resume=True, progress=False, command=f"paper {run.key}", **kwargs)
        return
    path = out / "config.toml"
    write_atomic(path, to_toml(cfg))
    if init is not None:
        raise ValueError(f"{run.key}: warm start (init) is implemented for three-layer only")
    _trainer(trainer_of(run.method))(
        config=str(path),
        out=str(out),
        resume=True,
        steps=episodes,
        seed=None,
        progress=False,
        command=f"paper {run.key}",
    )


class RunLocked(RuntimeError):
    """Another process is training this run folder."""


def _lock(out: Path) -> Any:
    """An exclusive, non-blocking ``flock`` on ``<out>/train.lock`` (released when the process
    dies, so a killed queue leaves no stale lock); a second trainer of the folder is refused."""
    import fcntl

    fh = open(out / LOCK, "a+", encoding="utf-8")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.seek(0)
        holder = fh.read().strip() or "?"
        fh.close()
        raise RunLocked(
            f"{out}: another process (pid {holder}) is training this run ({out / LOCK} is locked)"
        ) from None
    fh.seek(0)
    fh.truncate()
    fh.write(f"{os.getpid()}\n")
    fh.flush()
    return fh


#: The run folder's lock file, the trainer's files a chunk rewrites (restored from the chunk's
#: snapshot when the chunk was interrupted), the chunk journal and the snapshot's folder.
LOCK = "train.lock"
TRAINER_FILES = ("checkpoint.pt", "resume.pt", "metrics.csv", "eval.csv", "run.json", "curve.png")
CHUNK = "chunk.json"
SNAPSHOT = ".chunk-start"


def _snapshot(out: Path) -> None:
    """Hard links (copies where links fail) of the trainer's files as they are now, a
    consistent state, in ``<out>/.chunk-start/``. The trainers replace their files by rename
    (write_atomic), so a link keeps the old bytes however the chunk ends."""
    new = out / (SNAPSHOT + ".new")
    shutil.rmtree(new, ignore_errors=True)
    new.mkdir()
    for name in TRAINER_FILES:
        src = out / name
        if src.is_file():
            try:
                os.link(src, new / name)
            except OSError:
                shutil.copy2(src, new / name)
    shutil.rmtree(out / SNAPSHOT, ignore_errors=True)
    new.rename(out / SNAPSHOT)


def _journal(out: Path, state: str, start: int, end: int) -> None:
    write_atomic(out / CHUNK, json.dumps({"state": state, "from": start, "to": end}) + "\n")


def repair(out: Path) -> str | None:
    """Undo a chunk a kill interrupted: the trainer writes checkpoint.pt, resume.pt,
    metrics.csv, eval.csv, curve.png and run.json one after another, so a kill between them
    left e.g. resume.pt at the chunk's end but run.json at its start (every rerun then failed
    "trainer stopped at episode 0, expected 3") or metrics.csv without the chunk's rows (lost
    for good). The chunk journal says a chunk was running: its start state comes back from the
    snapshot and the chunk is trained again (same seed, same resume state: the same chunk).
    Returns what was done, or None."""
    try:
        j = json.loads((out / CHUNK).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(j, dict) or j.get("state") != "running":
        return None
    snap = out / SNAPSHOT
    if not snap.is_dir():
        raise RuntimeError(f"{out}: a chunk was interrupted ({CHUNK}) and its snapshot {snap} is gone")
    for name in TRAINER_FILES:
        live, kept = out / name, snap / name
        if kept.is_file():
            tmp = out / f".{name}.restore"
            shutil.copy2(kept, tmp)
            os.replace(tmp, live)
        elif live.exists():
            live.unlink()
    _journal(out, "done", int(j.get("from", 0)), int(j.get("from", 0)))
    return f"interrupted chunk {j.get('from')} -> {j.get('to')} undone: back to episode {j.get('from')}"


def execute(run: Run, runs_dir: str | Path) -> dict[str, Any]:
    """Train ``run`` to its episode count in chunks, evaluating after each; returns a summary.
    Already-done chunks and curve rows are skipped. The run folder is locked while it trains
    (:func:`_lock`) and a chunk a kill interrupted is undone first (:func:`repair`)."""
    out = run.out(runs_dir)
    out.mkdir(parents=True, exist_ok=True)
    fh = _lock(out)
    try:
        return _execute(run, runs_dir, out)
    finally:
        fh.close()


def _execute(run: Run, runs_dir: str | Path, out: Path) -> dict[str, Any]:
    import torch

    torch.set_num_threads(1)
    repaired = repair(out)
    run = _keep_chunking(run, out)
    write_atomic(out / "spec.json", json.dumps(spec_dict(run), indent=1) + "\n")
    if trainer_of(run.method) == "three-layer":
        write_atomic(out / "config.toml", to_toml(run.config))
    init = Path(runs_dir) / run.init / "checkpoint.pt" if run.init else None
    if init is not None and not init.is_file():
        raise FileNotFoundError(f"{run.key}: its init run {run.init} has no checkpoint.pt")
    curve = read_rows(out / "curve.csv")
    have = {(int(r["episode"]), r["variant"]) for r in curve}
    insts = heldout.instances(run.eval_family, run.eval_count, run.eval_sizes)
    t0 = time.perf_counter()
    points = [0] if run.zero_point else []
    points += [*range(run.eval_every, run.episodes, run.eval_every), run.episodes]
    for ep in sorted(set(points)):
        variants = [v for v in run.variants if (ep, v) not in have]
        if not variants:
            continue
        if episodes_done(out) > ep:  # the run went past this point before it was evaluated
            continue  # (a queue stopped mid-chunk): that curve point stays missing
        if episodes_done(out) < ep or not (out / "checkpoint.pt").is_file():
            start = episodes_done(out)
            _snapshot(out)
            _journal(out, "running", start, ep)
            _train_to(run, out, ep, init if start == 0 and not (out / "resume.pt").is_file() else None)
            _journal(out, "done", start, ep)
        done = episodes_done(out)
        if done != ep:
            raise RuntimeError(f"{run.key}: trainer stopped at episode {done}, expected {ep}")
        for v in variants:
            te = time.perf_counter()
            metrics = heldout.evaluate(
                run.method, out / "checkpoint.pt", insts, dynamic=run.env == "dynamic", variant=v
            )
            curve.append(
                {
                    "episode": ep,
                    "variant": v,
                    **metrics,
                    "train_wall_s": _train_wall(out),
                    "eval_s": time.perf_counter() - te,
                }
            )
            have.add((ep, v))
        if variants:
            curve.sort(key=lambda r: (int(r["episode"]), str(r["variant"])))
            write_rows(out / "curve.csv", CURVE_COLUMNS, curve)
    return {
        "key": run.key,
        "episodes": run.episodes,
        "wall_s": time.perf_counter() - t0,
        "train_wall_s": _train_wall(out),
        **({"repaired": repaired} if repaired else {}),
    }


def _keep_chunking(run: Run, out: Path) -> Run:
    """A run extended to more episodes (a larger budget) keeps the ``checkpoint_every`` it
    started with: the trainers resume only under the same config (episodes aside)."""
    import dataclasses

    try:
        before = json.loads((out / "spec.json").read_text(encoding="utf-8"))["config"]["checkpoint_every"]
    except (OSError, ValueError, KeyError, TypeError):
        return run
    if before == run.config.get("checkpoint_every"):
        return run
    return dataclasses.replace(run, config={**run.config, "checkpoint_every": before})


def spec_dict(run: Run) -> dict[str, Any]:
    return {
        "experiment": run.experiment,
        "arm": run.arm,
        "seed": run.seed,
        "method": run.method,
        "env": run.env,
        "config": dict(run.config),
        "eval_family": run.eval_family,
        "eval_sizes": list(run.eval_sizes) if run.eval_sizes else None,
        "eval_count": run.eval_count,
        "eval_every": run.eval_every,
        "variants": list(run.variants),
        "init": run.init,
        "meta": dict(run.meta),
        "zero_point": run.zero_point,
    }


def _execute_logged(run: Run, runs_dir: str) -> dict[str, Any]:
    try:
        return {"ok": True, **execute(run, runs_dir)}
    except Exception as exc:  # a failed run is logged and reported missing; the queue goes on
        return {
            "ok": False,
            "key": run.key,
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(limit=6),
        }


# --------------------------------------------------------------------------------- queue
def run_queue(
    runs: Sequence[Run],
    runs_dir: str | Path,
    *,
    jobs: int = 1,
    log: Path | None = None,
    echo: Callable[[str], None] | None = None,
    work: Callable[[Run, str], dict[str, Any]] | None = None,
) -> dict[str, dict[str, Any]]:
    """Run every run not yet done, ``jobs`` at a time, in the given order (a run waits for the
    run its ``init`` names). Returns key -> summary (``ok``, ``wall_s`` or ``error``).
    ``work``: what runs one run (default :func:`_execute_logged`; a module-level function, as
    the pool pickles it)."""
    work = work or _execute_logged
    runs_dir = str(runs_dir)
    keys = [r.key for r in runs]
    if len(set(keys)) != len(keys):
        raise ValueError("duplicate run keys in the queue")
    results: dict[str, dict[str, Any]] = {}

    def say(text: str) -> None:
        line = f"{time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())} {text}"
        if log is not None:
            log.parent.mkdir(parents=True, exist_ok=True)
            with log.open("a", encoding="utf-8") as fh:
                fh.write(line + "\n")
        if echo is not None:
            echo(line)

    pending = []
    for r in runs:
        if is_done(r, runs_dir):
            results[r.key] = {"ok": True, "key": r.key, "skipped": True}
        else:
            pending.append(r)
    say(f"queue: {len(runs)} runs, {len(pending)} to do, jobs {jobs}")

    def ready(r: Run) -> bool | None:
        """True: can start; False: wait; None: its init run failed."""
        if r.init is None or r.init not in keys:
            return True
        dep = results.get(r.init)
        if dep is None:
            return False
        return True if dep.get("ok") else None

    def finish(res: dict[str, Any]) -> None:
        results[res["key"]] = res
        if res.get("ok"):
            if res.get("repaired"):
                say(f"repaired {res['key']}: {res['repaired']}")
            say(
                f"done {res['key']}: {res['episodes']} episodes, train {res['train_wall_s']:.0f}s, "
                f"total {res['wall_s']:.0f}s"
            )
        else:
            say(f"FAILED {res['key']}: {res['error']}\n{res.get('traceback', '')}")

    if jobs <= 1:
        while pending:
            r = next((r for r in pending if ready(r) is not False), None)
            if r is None:
                break
            pending.remove(r)
            if ready(r) is None:
                finish({"ok": False, "key": r.key, "error": f"init run {r.init} failed"})
                continue
            say(f"start {r.key}")
            finish(work(r, runs_dir))
        return results
    ctx = multiprocessing.get_context("spawn")
    # the workers die with this process (mrta_opt.bench's pattern): a killed queue left them
    # training, and a rerun then had two trainers on the same folders
    with cf.ProcessPoolExecutor(
        max_workers=jobs, mp_context=ctx, initializer=watch_parent, initargs=(os.getpid(),)
    ) as pool:
        running: dict[cf.Future, Run] = {}
        while pending or running:
            for r in list(pending):
                if len(running) >= jobs:
                    break
                state = ready(r)
                if state is None:
                    pending.remove(r)
                    finish({"ok": False, "key": r.key, "error": f"init run {r.init} failed"})
                elif state:
                    pending.remove(r)
                    say(f"start {r.key}")
                    running[pool.submit(work, r, runs_dir)] = r
            if not running:
                break
            done, _ = cf.wait(list(running), return_when=cf.FIRST_COMPLETED)
            for fut in done:
                r = running.pop(fut)
                try:
                    finish(fut.result())
                except Exception as exc:  # the worker process died
                    finish({"ok": False, "key": r.key, "error": f"{type(exc).__name__}: {exc}"})
    return results


# ----------------------------------------------------------------------------- reading
def curve(run: Run, runs_dir: str | Path, variant: str | None = None) -> list[dict[str, float]]:
    """The run's curve rows (numbers as floats), one variant (default: its first)."""
    v = variant or run.variants[0]
    rows = []
    for r in read_rows(run.out(runs_dir) / "curve.csv"):
        if r["variant"] == v:
            rows.append({k: (float(x) if x not in ("", None) else math.nan) for k, x in r.items() if k != "variant"})
    return rows


def status(run: Run, runs_dir: str | Path) -> str:
    """``done``, ``partial (E of N episodes)`` or ``missing``."""
    e = episodes_done(run.out(runs_dir))
    if e >= run.episodes and is_done(run, runs_dir):
        return "done"
    return f"partial ({e} of {run.episodes} episodes)" if e or curve(run, runs_dir) else "missing"


# ---------------------------------------------------------------------- Table 2's arms
#: Table 2's learned arms (H6's paper/table2/ evaluates their checkpoints).
TABLE2_ARMS = {
    "table2-A": ("static", "paper-table2", ("three-layer", "sac-flat", "two-stage")),
    "table2-B": ("dynamic", "paper-table2-dynamic", ("three-layer", "two-stage")),
}


def table2_runs(budget: Budget, methods_available: Callable[[str, str], bool] | None = None) -> list[Run]:
    """``table2-A/{three-layer,sac-flat,two-stage}`` on paper-table2 (Env A) and
    ``table2-B/{three-layer,two-stage}`` on paper-table2-dynamic (Env B), every budget seed;
    methods whose base config does not exist (yet) are left out."""
    ok = methods_available or base_exists
    return [
        make_run(budget, exp, method, seed, method=method, env=env, family=family)
        for exp, (env, family, methods) in TABLE2_ARMS.items()
        for method in methods
        if ok(method, env)
        for seed in budget.seeds
    ]


def base_exists(method: str, env: str) -> bool:
    name = BASE_CONFIGS.get((method, env))
    if name is None:
        return False
    try:
        return base_config_path(name).is_file()
    except KeyError:
        return False
