"""The one training loop every learned method runs on (three-layer, sac-flat, the sequence
pointer network, nco): seed, build, resume, act, update,
evaluate, checkpoint, and the CLI summary. A method subclasses :class:`Loop` and writes what
is its own — its networks and optimisers (:meth:`Loop.build`), acting on ``count`` episodes
(:meth:`Loop.act`), one gradient step (:meth:`Loop.update`), a held-out evaluation
(:meth:`Loop.evaluate`) and its inference checkpoint (:meth:`Loop.save_checkpoint`) —
and the loop does the rest the same way for all:

- **steps**: at most ``envs_per_step`` episodes a step, never across a checkpoint or
  evaluation boundary (:func:`steps`), so a resumed run takes the same steps as one never
  interrupted; ``updates_per_episode × count`` gradient steps after each; one metrics row per
  episode with the step's mean losses on it;
- **evaluation** every ``eval_every`` episodes and at the end (``eval.csv``, or the method's
  :attr:`Loop.eval_file`); **checkpoint**
  every ``checkpoint_every`` and at the end: ``checkpoint.pt``, ``resume.pt`` (networks,
  optimisers, replay buffers, both RNG states), ``metrics.csv``, ``eval.csv``, ``curve.png``
  and ``run.json``, each written atomically (:mod:`learned.kit.runfolder`);
- **resume**: one routine (:meth:`Loop.restore`) with one strictness: the saved config must
  equal the run's except in :attr:`Loop.resumable`; every network state is checked
  (:func:`learned.kit.checkpoint.check_state`); anything malformed is one CheckpointError.
  A method may read an older layout of its own (:meth:`Loop.upgrade`), and continue without
  a resume state from what it keeps instead (:meth:`Loop.restart`: nco's last weights);
- **stop**: SIGINT / SIGTERM (:class:`~learned.kit.runfolder.StopRequest`) end the run at the
  next step after writing the resume state;
- **summary**: :func:`summary_line`, what ``mrta train`` prints.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from pathlib import Path
from typing import Any, ClassVar, Iterator

import numpy as np
import torch

from mrta_opt.errors import InputError
from learned.kit import checkpoint as ckpt
from learned.kit import runfolder
from learned.kit.curve import Panel, plot
from learned.kit.progress import Progress

EVAL_METRICS = ("episode", "eval/objective_greedy", "eval/dis_cost_greedy", "eval/tasks_done_greedy")
#: The resume state's layout (``resume.pt``); files written before the key are read the same.
RESUME_FORMAT = "mrta-resume/1"


def steps(start: int, cfg: Any) -> Iterator[tuple[int, int]]:
    """``(first episode, episode count)`` of each training step from ``start``: at most
    ``envs_per_step`` episodes, never across a checkpoint or evaluation boundary, so a run
    resumed from a checkpoint takes the same steps as one never interrupted."""
    ep = start
    while ep < cfg.episodes:
        end = min(ep + cfg.envs_per_step, cfg.episodes)
        for every in (cfg.checkpoint_every, cfg.eval_every):
            if every:
                end = min(end, (ep // every + 1) * every)
        yield ep, end - ep
        ep = end


def _mean(values: list[float]) -> float:
    return statistics.fmean(values)


class Loop:
    """One training run of ``cfg`` into the folder ``out``; :meth:`run` trains it.

    ``resume``: continue from ``out/resume.pt`` when there is one (else start fresh, what the
    paper harness's first chunk relies on), unless ``require_resume`` (``mrta train
    --resume``: a missing state is refused). A fresh run refuses a folder that holds a run.
    ``init``: a checkpoint whose networks a fresh run starts from (:meth:`warm_start`).
    ``stop`` (entered): a signal it caught ends the run at the next step."""

    #: the method's name (``run.json``, the registry)
    method: ClassVar[str] = ""
    #: what one loop iteration counts, and the config field of the total
    unit: ClassVar[str] = "episode"
    total_field: ClassVar[str] = "episodes"
    #: the progress bar's label
    label: ClassVar[str] = "mrta train"
    #: metrics.csv's columns (the first is the row key), eval.csv's
    metrics: ClassVar[tuple[str, ...]] = ()
    eval_metrics: ClassVar[tuple[str, ...]] = EVAL_METRICS
    metrics_file: ClassVar[str] = "metrics.csv"
    #: the evaluations' file and its row key (the count done when it ran)
    eval_file: ClassVar[str] = "eval.csv"
    eval_key: ClassVar[str] = "episode"
    #: the resume state's file, and the inference checkpoint's
    state_file: ClassVar[str] = "resume.pt"
    checkpoint_file: ClassVar[str] = "checkpoint.pt"
    #: files ``--resume`` also continues from when the resume state is absent (:meth:`restart`)
    restart_files: ClassVar[tuple[str, ...]] = ()
    #: config fields a resume may change (they do not change what the finished run computes)
    resumable: ClassVar[tuple[str, ...]] = ("episodes", "envs_per_step")
    #: a row's key is the episode it logs (0-based: ``key_offset`` 0) or the step after it (1)
    key_offset: ClassVar[int] = 0
    #: the curve's panels (one per logged quantity) and its x axis (a metrics column; None: the row key)
    panels: tuple[Panel, ...] = ()  # (a method may set its own per run: nco's depend on the objective)
    curve_x: ClassVar[str | None] = None

    def __init__(
        self,
        cfg: Any,
        out: str | Path,
        *,
        resume: bool = False,
        progress: bool = True,
        command: str = "",
        init: str | Path | None = None,
        require_resume: bool = False,
        stop: runfolder.StopRequest | None = None,
        plot: bool = True,
        config_path: str | Path | None = None,
    ):
        self.cfg, self.out = cfg, Path(out)
        self.resume, self.require_resume, self.init = resume, require_resume, init
        self.progress, self.command, self.stop, self.plot = progress, command, stop, plot
        #: the TOML the config came from (``mrta train --config``), when there is one
        self.config_path = config_path
        self.nets: dict[str, torch.nn.Module] = {}
        self.opts: dict[str, torch.optim.Optimizer] = {}
        self.buffers: dict[str, Any] = {}
        self.rows: list[dict[str, Any]] = []
        self.evals: list[dict[str, Any]] = []
        self.wall = 0.0

    # ------------------------------------------------------------------ the method's part
    def seed(self) -> None:
        """Every random draw of the run comes from these two generators (resume restores both)."""
        self.rng: np.random.Generator | None = np.random.default_rng(self.cfg.seed)
        self.gen = torch.Generator().manual_seed(self.cfg.seed)

    def build(self) -> None:
        """Set ``self.nets``, ``self.opts`` and ``self.buffers`` (name -> object with
        ``state_dict`` / ``load_state_dict``), and whatever acting needs."""
        raise NotImplementedError

    def act(self, first: int, count: int) -> list[dict[str, Any]]:
        """Act on ``count`` episodes from episode ``first``, store their transitions; one
        metrics row each (without ``episode``, losses or wall time)."""
        raise NotImplementedError

    def update(self) -> dict[str, float]:
        """One gradient step; its losses and diagnostics (none before a buffer holds a batch)."""
        raise NotImplementedError

    def evaluate(self) -> dict[str, Any]:
        """The held-out evaluation (one eval.csv row, without ``episode``)."""
        raise NotImplementedError

    def save_checkpoint(self, done: int) -> None:
        """The inference checkpoint (what the method's solver loads) at ``done``."""
        raise NotImplementedError

    def saved_config(self, data: dict[str, Any], where: str) -> Any:
        """The config a resume state recorded (``data``: its dict); legacy defaults go here."""
        return type(self.cfg).from_dict(data, source=where)

    def warm_start(self, init: str | Path) -> None:
        raise InputError("init", f"{self.method or 'this method'} has no warm start")

    def upgrade(self, state: dict[str, Any], path: Path) -> dict[str, Any]:
        """A resume state of an older layout of this method's, in the kit's (identity by default)."""
        return state

    def begin(self, start: int) -> None:
        """After the resume (or the warm start), before the first step from ``start``: what only
        a run that goes ahead needs (its data, its reference values). Nothing by default."""

    def restart(self) -> tuple[int, float] | None:
        """A ``--resume`` without a resume state: ``(step, wall seconds)`` continued from what
        the method keeps instead (one of :attr:`restart_files`), or None (a fresh run)."""
        return None

    def curve_title(self, done: int) -> str:
        return f"{self.method} {getattr(self.cfg, 'env', '')}, seed {self.cfg.seed}: {done} {self.unit}s"

    def summary_extra(self, res: dict[str, Any]) -> str:
        """What the CLI summary adds after the evaluation (training diagnostics)."""
        return ""

    def summary(self, res: dict[str, Any], label: str = "") -> str:
        """What ``mrta train`` prints after the run (:func:`summary_line`)."""
        return summary_line(
            res, self.out, label=label, unit=self.unit, total_field=self.total_field, extra=self.summary_extra(res)
        )

    def progress_metrics(self, rows: list[dict[str, Any]]) -> dict[str, Any]:
        key = "charts/episode_return"
        out = {"return": _mean([r[key] for r in rows]) if rows and all(key in r for r in rows) else None}
        out["eval"] = self.evals[-1].get("eval/objective_greedy") if self.evals else None
        return out

    # ---------------------------------------------------------------------- the loop's part
    @property
    def total(self) -> int:
        return int(getattr(self.cfg, self.total_field))

    def chunks(self, start: int) -> Iterator[tuple[int, int]]:
        return steps(start, self.cfg)

    def train_step(self, first: int, count: int) -> list[dict[str, Any]]:
        """:meth:`act`, then ``updates_per_episode × count`` :meth:`update` steps (the replay
        of ``count`` one-episode steps); the rows with the step's mean losses on each."""
        acted = self.act(first, count)
        losses: dict[str, list[float]] = {}
        for _ in range(self.cfg.updates_per_episode * count):
            for key, v in self.update().items():
                losses.setdefault(key, []).append(v)
        mean = {k: _mean(v) for k, v in losses.items()}
        self.wall = time.perf_counter() - self.t0
        return [
            {self.metrics[0]: first + x, **r, **mean, "charts/wall_s": round(self.wall, 2)} for x, r in enumerate(acted)
        ]

    def eval_due(self, done: int) -> bool:
        every = getattr(self.cfg, "eval_every", 0)
        return bool(every) and (done % every == 0 or done == self.total)

    def checkpoint_due(self, done: int) -> bool:
        return done % self.cfg.checkpoint_every == 0 or done == self.total

    def out_of_time(self) -> bool:
        """Whether the run should stop before its next step (a method's time budget)."""
        return False

    def state(self, done: int) -> dict[str, Any]:
        """The resume state at ``done``: everything the next step depends on."""
        return {
            "format": RESUME_FORMAT,
            "config": json.dumps(self.cfg.to_dict()),
            "episode": done,
            "wall_s": self.wall,
            "networks": {k: v.state_dict() for k, v in self.nets.items()},
            "optimizers": {k: v.state_dict() for k, v in self.opts.items()},
            **{k: b.state_dict() for k, b in self.buffers.items()},
            "rng": json.dumps(self.rng.bit_generator.state if self.rng is not None else None),
            "torch_rng": self.gen.get_state(),
        }

    def restore(self, path: Path) -> tuple[int, float]:
        """Load the resume state at ``path`` into this run; ``(episode, wall seconds)``. A file
        that is not one, or was written with another config, is one CheckpointError."""
        state = ckpt.load_file(path)
        if not isinstance(state, dict):
            raise ckpt.CheckpointError(str(path), f"expected a resume state, got {type(state).__name__}")
        state = self.upgrade(state, path)
        keys = ("config", "episode", "wall_s", "networks", "optimizers", *self.buffers, "rng", "torch_rng")
        missing = [k for k in keys if k not in state]
        if missing:
            raise ckpt.CheckpointError(f"{path}:{missing[0]}", f"missing (not a {self.method} resume state)")
        try:
            saved = self.saved_config(json.loads(state["config"]), f"{path}:config")
        except (TypeError, ValueError) as exc:  # InputError included
            raise ckpt.CheckpointError(f"{path}:config", str(exc)[:300]) from None
        there = self.cfg.changed(saved, self.resumable)
        if there:
            may = " and ".join(f"`{k}`" for k in self.resumable[:2]) + (", ..." if len(self.resumable) > 2 else "")
            raise ckpt.CheckpointError(
                str(path),
                f"was written with a different config ({', '.join(there[:4])} there; only {may} may change on resume)",
            )
        if not isinstance(state["networks"], dict) or set(state["networks"]) != set(self.nets):
            raise ckpt.CheckpointError(f"{path}:networks", f"expected the networks {sorted(self.nets)}")
        for name, sd in state["networks"].items():
            ckpt.check_state(self.nets[name], sd, f"{path}:networks.{name}")
        episode, wall = state["episode"], state["wall_s"]
        if isinstance(episode, bool) or not isinstance(episode, int) or episode < 0:
            raise ckpt.CheckpointError(f"{path}:episode", f"expected an integer >= 0, got {episode!r}"[:200])
        if isinstance(wall, bool) or not isinstance(wall, (int, float)) or not 0 <= wall < math.inf:
            raise ckpt.CheckpointError(f"{path}:wall_s", f"expected seconds >= 0, got {wall!r}"[:200])
        try:
            for name, sd in state["networks"].items():
                self.nets[name].load_state_dict(sd)
            if not isinstance(state["optimizers"], dict) or set(state["optimizers"]) != set(self.opts):
                raise ValueError(f"expected the optimisers {sorted(self.opts)}")
            for name, sd in state["optimizers"].items():
                self.opts[name].load_state_dict(sd)
            for name, buf in self.buffers.items():
                buf.load_state_dict(state[name])
            rng = json.loads(state["rng"])
            if self.rng is not None:
                self.rng.bit_generator.state = rng
            self.gen.set_state(state["torch_rng"])
        except Exception as exc:  # optimiser, buffer or RNG state of the wrong form
            raise ckpt.CheckpointError(str(path), f"cannot resume from it ({ckpt.why(exc)})") from None
        return episode, float(wall)

    def save_all(self, done: int) -> None:
        """The checkpoint, the resume state, the logs, the curve and run.json at ``done``."""
        out = self.out
        self.save_checkpoint(done)
        ckpt.save(out / self.state_file, self.state(done))
        runfolder.write_csv(out / self.metrics_file, self.metrics, self.rows)
        evaluates: int = getattr(self.cfg, "eval_every", 0)
        if self.eval_metrics and evaluates:
            runfolder.write_csv(out / self.eval_file, self.eval_metrics, self.evals)
        if self.plot and self.panels:
            plot(
                out / "curve.png",
                self.rows,
                self.panels,
                title=self.curve_title(done),
                x=self.curve_x or self.metrics[0],
                evals=self.evals,
                unit=self.unit,
            )
        runfolder.write_run_json(
            out,
            {
                "command": self.command,
                "method": self.method,
                f"{self.unit}s_done": done,
                "wall_s": round(self.wall, 1),
                "config": self.cfg.to_dict(),
            },
        )

    def run(self) -> dict[str, Any]:
        out = self.out
        if not self.resume:
            runfolder.check_fresh(out)
        elif self.require_resume:
            runfolder.check_resumable(out, self.state_file, self.restart_files)
        out.mkdir(parents=True, exist_ok=True)
        torch.set_num_threads(self.cfg.threads)
        self.seed()
        self.build()
        start, wall0 = 0, 0.0
        if self.resume and (out / self.state_file).is_file():
            start, wall0 = self.restore(out / self.state_file)
        elif self.resume and (restarted := self.restart()) is not None:
            start, wall0 = restarted
        elif self.init is not None:
            self.warm_start(self.init)
        self.begin(start)
        if start:  # the logs the resume point covers (later rows are redone)
            self.rows = list(runfolder.read_rows(out / self.metrics_file, self.metrics[0], start + self.key_offset))
            self.evals = list(runfolder.read_rows(out / self.eval_file, self.eval_key, start + 1))
        self.t0, self.wall = time.perf_counter() - wall0, wall0
        bar = Progress(self.total, start, unit=self.unit, label=self.label, enabled=self.progress)
        done, saved, interrupted = start, start, None
        for first, count in self.chunks(start):
            if self.out_of_time():
                break
            rows = self.train_step(first, count)
            done = first + count
            self.rows.extend(rows)
            if self.eval_due(done):
                self.evals.append({self.eval_key: done, **self.evaluate()})
            bar.update(count, **self.progress_metrics(rows))
            if self.checkpoint_due(done):
                self.save_all(done)
                saved = done
            if self.stop and done < self.total:  # a signal: keep the work (resume state here) and stop
                interrupted = self.stop.name
                break
        bar.close()
        if saved != done or not (out / self.checkpoint_file).is_file():
            self.save_all(done)
        return {
            self.total_field: self.total,
            "started_at": start,
            "wall_s": self.wall,
            "run_s": self.wall - wall0,
            "done": done,
            "last_eval": self.evals[-1] if self.evals else None,
            "interrupted": interrupted,
            "last_rows": self.rows[-50:],
        }


def summary_line(
    res: dict[str, Any],
    out: str | Path,
    *,
    label: str = "",
    unit: str = "episode",
    total_field: str = "episodes",
    extra: str = "",
) -> str:
    """What ``mrta train`` prints after a run: ``trained 40 episodes (0 -> 40) in 12s, 3.3
    episodes/s, held-out greedy objective 212.40 -> runs/x/checkpoint.pt``."""
    end = max(res[total_field], res["started_at"])  # a resumed run already past --episodes trains none
    done = end - res["started_at"]
    rate = f", {done / res['run_s']:.2f} {unit}s/s" if done and res["run_s"] > 0 else ""
    ev = res["last_eval"]
    tail = f", held-out greedy objective {float(ev['eval/objective_greedy']):.2f}" if ev else ""  # (eval.csv: str)
    return (
        f"trained {label}{done} {unit}s ({res['started_at']} -> {end}) in {res['wall_s']:.0f}s"
        f"{rate}{tail}{extra} -> {out}/checkpoint.pt"
    )


def cli(
    loop: type[Loop],
    config_type: Any,
    *,
    config: str,
    out: str,
    resume: bool,
    steps: int | None,
    seed: int | None,
    progress: bool,
    command: str,
    overrides: dict[str, Any] | None = None,
    guard: bool = False,
    label: str = "",
) -> str | tuple[str, int]:
    """``mrta train`` for a method on this loop (the entry points of ``mrta_opt.trainers``):
    the config from TOML, ``--set`` overrides, ``--episodes`` / ``--seed``; returns the summary
    line, or ``(line, exit status)`` when a signal stopped the run. ``guard`` (the command): a
    ``--resume`` without a resume state is refused and SIGINT / SIGTERM save a resume point."""
    cfg = config_type.from_toml(config)
    if overrides:
        cfg = config_type.from_dict({**cfg.to_dict(), **overrides}, source="--set")
    flags = {k: v for k, v in ((loop.total_field, steps), ("seed", seed)) if v is not None}
    if flags:
        cfg = config_type.from_dict({**cfg.to_dict(), **flags}, source="--episodes/--seed")
    with runfolder.StopRequest(enabled=guard) as stop:
        run = loop(
            cfg,
            out,
            resume=resume,
            progress=progress,
            command=command,
            require_resume=guard,
            stop=stop,
            config_path=config,
        )
        res = run.run()
    if res["interrupted"]:
        return runfolder.interrupted_line(stop, loop.unit, res["done"], Path(out), loop.state_file), stop.exit_status
    return run.summary(res, label)
