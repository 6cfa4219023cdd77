"""``nco`` training on the kit's loop (:class:`NcoLoop` on :class:`learned.kit.loop.Loop`):
REINFORCE with a POMO shared baseline, or behaviour cloning (``objective = "clone"``,
:mod:`learned.nco.clone`), on the device the config names (a GPU when ``device = "auto"`` and
torch sees one; CPU otherwise).

Cloning steps draw ``clone_batch`` labels (:meth:`learned.nco.clone.Data.step`) and take one Adam
step on the teacher-forced loss. A fresh run may start from another run's weights (``init``:
fine-tuning a cloned policy with the shared baseline, ``rollouts`` >= 32 and ``min_batch``
instances per step).

Every step draws a batch of instances of one size (family, n, m, K and open/closed routes drawn
per step; seeds from 10**6 up, disjoint from every committed set and from the validation
seeds), optionally applies a random dihedral isometry per instance, builds ``rollouts``
plans per instance with distinct first moves, and takes one Adam step on
``-(R_i - mean_i R) · log π(plan_i)`` (R = eq. 4 / V, computed in torch; the first move's
log-probability is included, an approximation for the without-replacement first draws).

A step's randomness depends only on ``(seed, step)``, so a resumed run continues exactly as an
uninterrupted one would. The run directory holds the kit's ``resume.pt`` (model, optimizer,
the step, the instances seen and the best validation score; the layout before the kit's,
``mrta-nco/2+resume``, is still read), ``last.pt`` (the weights at the last checkpoint: what
``--resume`` continues from when there is no resume.pt, with a fresh optimizer),
``checkpoint.pt`` (the best on validation so far), ``metrics.csv`` (one row a step),
``validation.csv``, ``curve.png``, ``run.json`` and ``config.toml``.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import torch

from mrta_opt.errors import InputError
from mrta_opt.evaluator import objective
from mrta_opt.generate import generate
from mrta_opt.instance import Instance
from mrta_opt.io import write_atomic, write_json
from learned.kit import checkpoint as kit_checkpoint
from learned.kit import runfolder
from learned.kit.curve import Panel
from learned.kit.loop import RESUME_FORMAT, Loop, cli
from learned.nco import checkpoint, clone
from learned.nco.config import NcoConfig
from learned.nco.features import encode
from learned.nco.model import param_groups
from learned.nco.rollout import make_batch, rollout

TRAIN_SEED0 = 10**6
#: validation instances (seeds 100-102: disjoint from training and from the committed seeds 0-9)
VALIDATION = (("paper-static", 40, 8), ("uniform", 50, 10), ("clustered", 50, 10), ("limited-robots", 50, 6))
VALIDATION_SEED0 = 100
METRICS = (
    "step",
    "instances",
    "wall_s",
    "family",
    "n",
    "m",
    "k",
    "closed",
    "batch",
    "value",
    "loss",
    "instances_per_s",
    "accuracy",
    "epoch",
)


def validation_set(seeds: int = 3) -> list[Instance]:
    return [generate(f, n=n, m=m, seed=VALIDATION_SEED0 + s) for f, n, m in VALIDATION for s in range(seeds)]


def _reference(out: Path, insts: list[Instance], iterations: int = 1000) -> dict[str, list[float]]:
    """The ``greedy`` solver's objective and PyVRP's (a deterministic budget of ``iterations``,
    as the labels' teacher; none when 0) on the validation set, cached in the run directory (a
    cache without PyVRP's, or with another budget, is completed)."""
    path = out / "validation_reference.json"
    names = [i.name for i in insts]
    ref: dict = {}
    if path.is_file():
        ref = json.loads(path.read_text())
        if ref.get("names") != names:
            ref = {}
    from mrta_opt.solvers.run import solve

    if "greedy" not in ref:
        ref["greedy"] = [float(solve("greedy", i, time_limit=30.0, seed=0)[0].objective) for i in insts]
    if iterations and (ref.get("pyvrp_iterations") != iterations or "pyvrp" not in ref):
        ref["pyvrp"] = [
            float(solve("pyvrp", i, time_limit=120.0, seed=0, params={"max_iterations": iterations})[0].objective)
            for i in insts
        ]
        ref["pyvrp_iterations"] = iterations
    write_json(path, {"names": names, **{k: v for k, v in ref.items() if k != "names"}})
    return ref


def device_of(name: str) -> torch.device:
    """The torch device of a config's ``device`` ("auto": cuda when available)."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise InputError("device", "cuda asked for, but torch sees no GPU")
    return torch.device(name)


def draw(cfg: NcoConfig, step: int) -> tuple[list[Instance], dict[str, Any]]:
    """The instances of training step ``step`` (deterministic in (seed, step))."""
    rng = np.random.default_rng([cfg.seed, step])
    family = cfg.families[int(rng.integers(len(cfg.families)))]
    n = int(rng.integers(cfg.n_tasks[0], cfg.n_tasks[1] + 1))
    ratio = float(rng.uniform(2.5, 8.0))
    m = int(np.clip(round(n / ratio), cfg.n_robots[0], cfg.n_robots[1]))
    k = int(cfg.k_values[int(rng.integers(len(cfg.k_values)))])
    closed = bool(rng.random() < cfg.closed_share)
    batch = int(np.clip(cfg.batch_cells // (cfg.rollouts * n * m), min(cfg.min_batch, cfg.max_batch), cfg.max_batch))
    base = TRAIN_SEED0 + (cfg.seed * 10**7 + step) * cfg.max_batch
    insts = [generate(family, n=n, m=m, k=k, seed=base + i) for i in range(batch)]
    if closed:
        insts = [i.replace(return_to_start=True) for i in insts]
    transforms = rng.integers(8, size=batch).tolist() if cfg.augment else [0] * batch
    deployed: list[Any] = [None] * batch
    if cfg.residual_share > 0:  # drawn after everything above, so residual_share = 0 runs are unchanged
        for b in range(batch):
            if rng.random() < cfg.residual_share:
                insts[b], deployed[b] = _as_residual(insts[b], rng)
    return insts, {
        "family": family,
        "n": n,
        "m": m,
        "k": k,
        "closed": int(closed),
        "batch": batch,
        "transforms": transforms,
        "deployed": deployed,
    }


def _as_residual(inst: Instance, rng: np.random.Generator) -> tuple[Instance, np.ndarray]:
    """A dynamic round's look: about a third of the robots deployed, having paid their
    activation cost and used part of their capacity."""
    dep = rng.random(inst.m) < 0.35
    left = np.where(dep[:, None], rng.uniform(0.2, 1.0, size=(inst.m, 1)), 1.0)
    return inst.replace(
        activation_cost=np.where(dep, 0.0, inst.activation_cost), capacity=inst.capacity * left
    ), dep.astype(float)


def greedy_objectives(model, insts: list[Instance], device: torch.device | str = "cpu") -> list[float]:
    """Objective (by the evaluator) of the model's greedy plan for each instance."""
    vals = []
    with torch.no_grad():
        for inst in insts:
            out = rollout(model, make_batch([encode(inst)]).to(device), 1, greedy=True, distinct_first=False)
            vals.append(objective(inst, out.routes(0, 0, inst.m)))
    return vals


VALIDATION_FIELDS = (
    "step",
    "instances",
    "wall_s",
    "objective",
    "greedy_solver",
    "gap_to_greedy_pct",
    "median_gap_pct",
    "pyvrp",
    "gap_to_pyvrp_pct",
    "median_gap_to_pyvrp_pct",
    "holdout_loss",
    "holdout_accuracy",
)
#: config fields a resume may change: they do not change a step's draws or its update
#: (``lr`` / ``scalar_lr``: a resumed run takes the config's rates, what a schedule by hand needs)
RESUMABLE = (
    "steps",
    "threads",
    "device",
    "eval_every",
    "checkpoint_every",
    "lr",
    "scalar_lr",
    "init",
    "validation_pyvrp_iterations",
)
#: the resume state's layout before the kit's (read, never written)
OLD_RESUME_FORMAT = checkpoint.FORMAT + "+resume"


def _same_network(saved: NcoConfig, cfg: NcoConfig, where: str) -> None:
    for key in ("dim", "layers", "heads", "ff"):
        if getattr(saved, key) != getattr(cfg, key):
            raise InputError(f"{where}:config.{key}", f"run has {getattr(saved, key)}, config says {getattr(cfg, key)}")


def _toml(cfg: NcoConfig) -> str:
    return "".join(f"{k} = {json.dumps(v)}\n" for k, v in cfg.to_dict().items())


class Tally:
    """What a run counts besides its step: the training instances seen and the best validation
    score so far (a resume state's ``tally``)."""

    def __init__(self) -> None:
        self.seen, self.best = 0, float("-inf")

    def state_dict(self) -> dict[str, Any]:
        return {"instances": self.seen, "best": float(self.best)}

    def load_state_dict(self, state: Any) -> None:
        seen, best = state["instances"], state["best"]
        if isinstance(seen, bool) or not isinstance(seen, int) or seen < 0:
            raise ValueError(f"tally.instances: expected an integer >= 0, got {seen!r}")
        if isinstance(best, bool) or not isinstance(best, (int, float)) or math.isnan(best):
            raise ValueError(f"tally.best: expected a number, got {best!r}")
        self.seen, self.best = seen, float(best)


class NcoLoop(Loop):
    """nco on the kit's loop: one step is one gradient step on one batch (:meth:`train_step`
    replaces act + update: no replay); a metrics row each step, a validation row every
    ``eval_every`` steps (``validation.csv``), the resume state every ``checkpoint_every``.
    ``last.pt`` is the inference file of each checkpoint, ``checkpoint.pt`` the best on
    validation. ``log`` takes the run's messages (the validation lines); ``max_wall_s`` ends
    the run after that many seconds of this invocation (at least one step)."""

    method = "nco"
    unit = "step"
    total_field = "steps"
    label = "mrta train nco"
    metrics = METRICS
    eval_metrics = VALIDATION_FIELDS
    eval_file = "validation.csv"
    eval_key = "step"
    checkpoint_file = "last.pt"
    restart_files = ("last.pt",)
    resumable = RESUMABLE
    key_offset = 1
    curve_x = "instances"

    def __init__(
        self, cfg: NcoConfig, out: str | Path, *, log: Any = print, max_wall_s: float | None = None, **kwargs: Any
    ):
        super().__init__(cfg, out, **kwargs)
        if self.init is None and cfg.init:
            self.init = cfg.init
        self.log, self.max_wall_s = log, max_wall_s
        self.step, self.ran = 0, 0

    # ------------------------------------------------------------------------ set-up
    def seed(self) -> None:
        # the weights from cfg.seed (checkpoint.build, forked RNG); every draw from (seed, step)
        self.rng = None
        self.gen = torch.Generator().manual_seed(self.cfg.seed)

    def build(self) -> None:
        cfg = self.cfg
        self.dev = device_of(cfg.device)
        self.model = checkpoint.build(cfg, seed=cfg.seed).to(self.dev)
        self.nets = {"model": self.model}
        self.opts = {"model": torch.optim.Adam(param_groups(self.model, cfg.lr, cfg.scalar_lr))}
        self.tally = Tally()
        self.buffers = {"tally": self.tally}
        clone_run = cfg.objective == "clone"
        self.panels = (
            Panel(
                "label-move accuracy" if clone_run else "mean rollout value (eq. 4 / V)",
                "accuracy" if clone_run else "value",
            ),
            Panel(
                "validation: greedy decode on the held-out instances",
                None,
                evals=("gap_to_greedy_pct", "median_gap_to_pyvrp_pct"),
                eval_label=("mean gap to the greedy solver", "median gap to PyVRP"),
                ylabel="gap (%)",
                hline=0.0,
            ),
        )

    def warm_start(self, init: str | Path) -> None:
        _, start_from, _ = checkpoint.load(init)
        _same_network(checkpoint.config_of(init), self.cfg, str(init))
        self.model.load_state_dict(start_from.state_dict())
        self.log(f"weights from {init}")

    def upgrade(self, state: dict[str, Any], path: Path) -> dict[str, Any]:
        """A resume state of the layout before the kit's (``mrta-nco/2+resume``), in the kit's."""
        if state.get("format") != OLD_RESUME_FORMAT:
            return state
        for key in ("config", "step", "wall_s", "instances", "best", "model", "optimizer"):
            if key not in state:
                raise kit_checkpoint.CheckpointError(f"{path}:{key}", "missing (not an nco resume state)")
        return {
            "format": RESUME_FORMAT,
            "config": json.dumps(state["config"]),
            "episode": state["step"],
            "wall_s": state["wall_s"],
            "networks": {"model": state["model"]},
            "optimizers": {"model": state["optimizer"]},
            "tally": {"instances": state["instances"], "best": state["best"]},
            "rng": json.dumps(None),
            "torch_rng": self.gen.get_state(),
        }

    def restart(self) -> tuple[int, float] | None:
        """A warm restart from ``last.pt`` alone (what the repository keeps of a run: its
        resume.pt with Adam's moments is over the size budget): the weights and the step, the
        counts from the logs; the optimizer starts afresh."""
        last = self.out / "last.pt"
        if not last.is_file():
            return None
        saved, weights, data = checkpoint.load(last)
        _same_network(saved, self.cfg, str(last))
        self.model.load_state_dict(weights.state_dict())
        step = data["step"]
        rows = runfolder.read_rows(self.out / self.metrics_file, "step", step + 1)
        wall, self.tally.seen = (float(rows[-1]["wall_s"]), int(rows[-1]["instances"])) if rows else (0.0, 0)
        vrows = runfolder.read_rows(self.out / self.eval_file, "step", step + 1)
        ref = [abs(float(r["greedy_solver"])) for r in vrows]
        self.tally.best = max((float(r["objective"]) / g for r, g in zip(vrows, ref) if g), default=float("-inf"))
        self.log(f"warm restart from {last} at step {step} (no resume.pt: fresh optimizer state)")
        return step, wall

    def begin(self, start: int) -> None:
        cfg, out = self.cfg, self.out
        self.step = start
        for group, lr in zip(self.opts["model"].param_groups, (cfg.lr, cfg.scalar_lr)):
            group["lr"] = lr  # the config's rates, not a resume state's
        if not runfolder.keep_input(out / "config.toml", self.config_path):  # (--config DIR/config.toml -o DIR)
            write_atomic(out / "config.toml", _toml(cfg))
        self.val = validation_set(cfg.validation_seeds)
        refs = _reference(out, self.val, cfg.validation_pyvrp_iterations)
        self.ref = refs["greedy"]
        self.ref_pyvrp = refs.get("pyvrp") if cfg.validation_pyvrp_iterations else None
        self.labels: clone.Data | None = None
        if cfg.objective == "clone":
            self.labels = clone.Data(clone.read(cfg.labels), cfg.label_holdout, cfg.clone_batch, cfg.seed)
            self.log(
                f"{len(self.labels.train)} training labels, {len(self.labels.holdout)} held out, "
                f"{self.labels.batches_per_epoch()} steps per epoch"
            )
        self.clock0 = time.perf_counter()

    # ------------------------------------------------------------------------ the steps
    def chunks(self, start: int) -> Iterator[tuple[int, int]]:
        return ((step, 1) for step in range(start, self.cfg.steps))

    def out_of_time(self) -> bool:
        return self.max_wall_s is not None and self.ran > 0 and time.perf_counter() - self.clock0 >= self.max_wall_s

    def train_step(self, first: int, count: int) -> list[dict[str, Any]]:
        cfg, model, dev, opt = self.cfg, self.model, self.dev, self.opts["model"]
        step = first
        model.train()
        ts = time.perf_counter()
        if self.labels is not None:
            encs, plans, info = clone.step_rows(cfg, self.labels, step)
            forced = clone.teacher_forced(model, encs, plans, dev)
            accuracy: float | str = round(forced.accuracy, 4)
            loss, value = forced.loss, float(forced.value.mean())
        else:
            insts, info = draw(cfg, step)
            batch = make_batch(
                [
                    encode(i, transform=t, deployed=d)
                    for i, t, d in zip(insts, info.pop("transforms"), info.pop("deployed"))
                ]
            ).to(dev)
            gen = torch.Generator(device=dev).manual_seed(int(cfg.seed) * 1_000_003 + step)
            res = rollout(model, batch, cfg.rollouts, generator=gen)
            adv = res.value - res.value.mean(dim=1, keepdim=True)
            loss = -(adv.detach() * res.logp).mean()
            value, accuracy = float(res.value.mean()), ""
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
        opt.step()
        self.step = step = step + 1
        self.ran += 1
        self.tally.seen += int(info["batch"])
        dt = time.perf_counter() - ts
        self.wall = time.perf_counter() - self.t0
        self.loss, self.value = float(loss.detach()), value
        return [
            {
                **info,
                "step": step,
                "instances": self.tally.seen,
                "wall_s": round(self.wall, 2),
                "value": round(value, 5),
                "loss": round(self.loss, 6),
                "instances_per_s": round(int(info["batch"]) / dt, 2),
                "accuracy": accuracy,
            }
        ]

    def progress_metrics(self, rows: list[dict[str, Any]]) -> dict[str, Any]:
        return {"loss": round(self.loss, 3)} if self.labels is not None else {"value": round(self.value, 3)}

    def evaluate(self) -> dict[str, Any]:
        """Greedy decoding on the validation set against the greedy solver (and PyVRP); a new
        best score writes ``checkpoint.pt``."""
        model, ref, ref_pyvrp, step, seen = self.model, self.ref, self.ref_pyvrp, self.step, self.tally.seen
        model.eval()
        vals = greedy_objectives(model, self.val, self.dev)
        gaps = [100.0 * (r - v) / abs(r) if r else 0.0 for v, r in zip(vals, ref)]
        pgaps = [100.0 * (r - v) / abs(r) if r else 0.0 for v, r in zip(vals, ref_pyvrp or [])] or [float("nan")]
        labels = self.labels
        held = clone.holdout_metrics(model, labels.holdout, self.dev) if labels is not None and labels.holdout else {}
        score = float(np.mean(vals) / np.mean(np.abs(ref)))
        wall = time.perf_counter() - self.t0
        row = {
            "instances": seen,
            "wall_s": round(wall, 1),
            "objective": round(float(np.mean(vals)), 3),
            "greedy_solver": round(float(np.mean(ref)), 3),
            "gap_to_greedy_pct": round(float(np.mean(gaps)), 3),
            "median_gap_pct": round(float(np.median(gaps)), 3),
            "pyvrp": round(float(np.mean(ref_pyvrp)), 3) if ref_pyvrp else "",
            "gap_to_pyvrp_pct": round(float(np.mean(pgaps)), 3) if ref_pyvrp else "",
            "median_gap_to_pyvrp_pct": round(float(np.median(pgaps)), 3) if ref_pyvrp else "",
            **{k: round(v, 5) for k, v in held.items()},
        }
        if score > self.tally.best:
            self.tally.best = score
            checkpoint.save(
                self.out / "checkpoint.pt",
                self.cfg,
                model,
                step,
                {
                    "validation": {
                        "step": step,
                        "objective": float(np.mean(vals)),
                        "gap_to_greedy_pct": float(np.mean(gaps)),
                        "median_gap_to_pyvrp_pct": float(np.median(pgaps)),
                    }
                },
            )
        self.log(
            f"step {step}: validation objective {np.mean(vals):.2f} (greedy solver {np.mean(ref):.2f}, "
            f"mean gap {np.mean(gaps):+.2f} %; median gap to PyVRP {np.median(pgaps):.2f} %)"
            + (
                f", held-out labels: loss {held['holdout_loss']:.3f}, accuracy {held['holdout_accuracy']:.3f}"
                if held
                else ""
            )
            + f", {seen} instances, {wall:.0f} s"
        )
        return row

    def save_checkpoint(self, done: int) -> None:
        checkpoint.save(self.out / "last.pt", self.cfg, self.model, done)

    def curve_title(self, done: int) -> str:
        return f"nco ({self.cfg.objective}), seed {self.cfg.seed}: {done} steps, {self.tally.seen} instances"

    def summary(self, res: dict[str, Any], label: str = "") -> str:
        best = self.out / "checkpoint.pt"
        why = "no validation has beaten the run's best yet" if self.evals else "no validation has run yet"
        where = best if best.is_file() else f"{self.out / 'last.pt'} (no checkpoint.pt: {why})"
        return (
            f"trained {res['done'] - res['started_at']} steps ({res['started_at']} -> {res['done']}), "
            f"{self.tally.seen} instances in {res['wall_s']:.0f}s -> {where}"
        )


def train(
    cfg: NcoConfig,
    out: str | Path,
    *,
    resume: bool = False,
    progress: bool = True,
    max_wall_s: float | None = None,
    log: Any = print,
    config_path: str | Path | None = None,
    stop: runfolder.StopRequest | None = None,
) -> dict[str, Any]:
    """Train (or continue: ``resume``) the run in ``out`` (:class:`NcoLoop`); returns a summary.
    ``config_path``: the TOML the config came from (never overwritten by the run's
    ``config.toml``); ``stop``: as :class:`learned.kit.loop.Loop` (the resume state is written
    at the step it stops after)."""
    loop = NcoLoop(
        cfg, out, resume=resume, progress=progress, log=log, max_wall_s=max_wall_s, config_path=config_path, stop=stop
    )
    res = loop.run()
    return {
        "steps": res["done"],
        "started_at": res["started_at"],
        "instances": loop.tally.seen,
        "wall_s": res["wall_s"],
        "best_validation": loop.tally.best,
        "interrupted": res["interrupted"],
    }


def cli_train(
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
) -> str | tuple[str, int]:
    """``mrta train`` for ``method = "nco"`` configs (entry point ``nco`` of the
    ``mrta_opt.trainers`` group, :func:`learned.kit.loop.cli`); ``--episodes`` sets the step
    count; a ``--resume`` needs resume.pt or last.pt."""
    return cli(
        NcoLoop,
        NcoConfig,
        config=config,
        out=out,
        resume=resume,
        steps=steps,
        seed=seed,
        progress=progress,
        command=command,
        overrides=overrides,
        guard=guard,
    )
