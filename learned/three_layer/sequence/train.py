"""Train the Sequence Optimization pointer network with REINFORCE (Bello et al. 2016).

Reads top to bottom like a CleanRL script: config → seeding → networks → loop → logging.

    python -m learned.three_layer.sequence.train --config learned/configs/sequence/sequence.toml \
        --out runs/sequence/main --export learned/checkpoints/sequence.pt [--resume]

Data: every step draws one size n uniform in [n_min, n_max] and ``batch`` instances of a robot
start and n tasks uniform on the map (coordinates normalised by the map size, so uniform on
[0, 1]²) — the subsets the upper layers hand to this layer. One n per batch keeps the batch
free of padding (the network handles padded batches too; evaluation uses them).

Baseline (``baseline``): ``"critic"`` is the paper's and Bello's learned critic, trained by MSE
on the sampled length; ``"greedy"`` is the self-critical baseline (Rennie et al. 2017): the
greedy decode of the current actor, one extra no-grad forward pass per step, and no critic is
trained (``losses/critic`` stays empty). The committed run uses ``"greedy"``: with one n per
batch drawn from 2..20 the critic's error stayed large (MSE ≈ 1 in unit-square lengths at
n = 20 after 800 steps, i.e. ~25 % of the path) and the greedy validation length stopped
improving, while the self-critical baseline is exact per instance and costs no extra network.

Randomness: parameters come from ``seed`` (:func:`pointer.build`, forked RNG); data and
action sampling use one ``torch.Generator`` seeded from ``seed + 1`` whose state is saved in
the checkpoint, so a resumed run draws the same stream as an uninterrupted one. Nothing reads
torch's global RNG. With a fixed thread count the run is deterministic on CPU.

Outputs in ``out``: ``checkpoint.pt`` (actor, critic, both optimizers, step, generator state,
config; resume with ``--resume``), ``scalars.csv`` (``charts/avg_length``, ``losses/actor``,
``losses/critic``, ...), ``curve.png``. ``--export`` writes the actor-only inference file
(:func:`pointer.save_policy`) plus a JSON sidecar with the command and config.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Iterator

import torch

from learned.kit import runfolder
from learned.kit.checkpoint import torch_load
from learned.kit.config import ConfigBase
from learned.kit.curve import Panel, plot
from learned.kit.loop import Loop, cli
from learned.three_layer.sequence.pointer import (
    PointerConfig,
    SequencePolicy,
    build,
    config_from_dict,
    path_length,
    save_policy,
)
from mrta_opt.errors import InputError
from mrta_opt.io import write_atomic

SCALARS = [
    "step",
    "n",
    "charts/avg_length",
    "charts/val_length_n20",
    "losses/actor",
    "losses/critic",
    "charts/entropy",
    "charts/lr",
    "charts/grad_norm",
    "charts/elapsed_s",
]


BASELINES = ("critic", "greedy", "samples")


@dataclass(frozen=True)
class SequenceConfig(ConfigBase):
    """Training settings of the pointer network (:class:`learned.kit.config.ConfigBase`). Paper
    values (Table 1) where it gives them; others from Bello et al."""

    nested: ClassVar = {"network": config_from_dict}

    #: selects this trainer in ``mrta train`` (learned.methods: ``sequence``)
    method: str = "sequence"

    network: PointerConfig = field(default_factory=PointerConfig)
    seed: int = 0
    steps: int = 10000
    """Optimizer steps (stops earlier if ``time_budget_s`` runs out)."""
    time_budget_s: float = 0.0
    """Wall-clock budget for this invocation (0 = none). Makes the stopping step machine-dependent;
    the checkpoint and the export record the step actually reached."""
    batch: int = 128
    n_min: int = 2
    n_max: int = 20
    map_size: float = 20.0
    """Table 1: 20 × 20 map; coordinates are divided by this."""
    return_to_start: bool = False
    """Closed tours (reward includes the leg back to the start)."""
    baseline: str = "critic"
    """``"critic"`` (paper, Bello), ``"greedy"`` (self-critical greedy rollout) or ``"samples"``
    (``samples`` rollouts per instance, each baselined by the mean of the others)."""
    samples: int = 8
    """Rollouts per instance with ``baseline = "samples"`` (the batch then holds
    ``batch × samples`` rollouts of ``batch`` instances)."""
    actor_lr: float = 1e-4
    """Table 1: actor_lr = 1e-4."""
    critic_lr: float = 1e-4
    """Table 1: critic_lr = 1e-4."""
    lr_decay: float = 1.0
    """Multiply both learning rates by this every ``lr_decay_every`` steps (Bello: 0.96 / 5000)."""
    lr_decay_every: int = 5000
    entropy_coef: float = 0.0
    """Weight of an entropy bonus (summed over decoding steps) in the actor loss; keeps the
    policy from collapsing onto one order before it is good (0 = plain REINFORCE)."""
    grad_clip: float = 1.0
    threads: int = 1
    log_every: int = 20
    val_every: int = 200
    val_instances: int = 256
    checkpoint_every: int = 500

    def __post_init__(self) -> None:
        if self.method != "sequence":
            raise InputError("method", f"expected 'sequence', got {self.method!r}")
        if not 1 <= self.n_min <= self.n_max:
            raise InputError("n_min", f"need 1 <= n_min <= n_max, got {self.n_min}, {self.n_max}")
        if self.baseline not in BASELINES:
            raise InputError("baseline", f"expected one of {BASELINES}, got {self.baseline!r}")
        if self.baseline == "samples" and self.samples < 2:
            raise InputError("samples", f"the leave-one-out baseline needs >= 2 samples, got {self.samples}")
        for name in ("steps", "batch", "threads", "log_every", "val_every", "checkpoint_every", "lr_decay_every"):
            if getattr(self, name) < 1:
                raise InputError(name, f"must be >= 1, got {getattr(self, name)}")

    @classmethod
    def load(cls, path: str | Path) -> SequenceConfig:
        return cls.from_toml(path)


#: The old name (the three-layer config is :class:`learned.three_layer.config.TrainConfig`).
TrainConfig = SequenceConfig


# Fields that may change between a run and its resumption without invalidating the state
# (changing entropy_coef turns the resumption into fine-tuning; the CSV keeps the history).
RESUMABLE = (
    "steps",
    "time_budget_s",
    "log_every",
    "val_every",
    "checkpoint_every",
    "threads",
    "entropy_coef",
)  # a loss weight: changing it on resume is fine-tuning


def sample_batch(gen: torch.Generator, batch: int, n: int) -> tuple[torch.Tensor, torch.Tensor]:
    """start: ``[batch, 2]``, locs: ``[batch, n, 2]``, uniform on the unit square."""
    return torch.rand(batch, 2, generator=gen), torch.rand(batch, n, 2, generator=gen)


def lr_at(base: float, cfg: SequenceConfig, step: int) -> float:
    return base * cfg.lr_decay ** (step // cfg.lr_decay_every)


def plot_curve(csv_path: Path, png_path: Path) -> None:
    """``curve.png`` of a run's ``scalars.csv`` (:func:`learned.kit.curve.plot`)."""
    rows = runfolder.read_rows(csv_path, "step")
    critic = any(r["losses/critic"] for r in rows)
    panels = (
        Panel(
            "sampled length / sqrt(n) (map units)",
            lambda r: float(r["charts/avg_length"]) / math.sqrt(max(int(r["n"]), 1)),
            smooth=False,
        ),
        Panel(
            "greedy length, fixed n=20 validation set (map units)", "charts/val_length_n20", smooth=False, marker="."
        ),
        Panel("losses/critic (MSE)", "losses/critic", smooth=False, log=True)
        if critic
        else Panel("losses/actor", "losses/actor", smooth=False),
    )
    plot(png_path, rows, panels, x="step", width=13 / 3)


def load_init(path: str | Path, actor) -> int:
    """Copy actor weights from an exported policy file (:func:`pointer.save_policy`) into
    ``actor`` (fine-tuning start); the network configs must match. Returns the step it had."""
    policy = SequencePolicy.load(path, expected=actor.config)
    actor.load_state_dict(policy.network.state_dict())
    data = torch_load(path)
    return int(data.get("step", 0))


class SequenceLoop(Loop):
    """REINFORCE on the kit's loop: one step is one batch of one size n (:meth:`train_step`
    replaces act + update: no replay); a row every ``log_every`` steps and at each validation;
    ``checkpoint.pt`` is the resume state (the inference file is ``--export``'s)."""

    method = "sequence"
    unit = "step"
    total_field = "steps"
    label = "sequence"
    metrics = tuple(SCALARS)
    eval_metrics = ()
    metrics_file = "scalars.csv"
    state_file = "checkpoint.pt"
    resumable = RESUMABLE
    key_offset = 1

    def seed(self) -> None:
        # parameters from cfg.seed (pointer.build, forked RNG), data and actions from one generator
        self.rng = None
        self.gen = torch.Generator().manual_seed(self.cfg.seed + 1)

    def build(self) -> None:
        cfg = self.cfg
        self.actor, self.critic = build(cfg.network, cfg.seed)
        self.nets = {"actor": self.actor, "critic": self.critic}
        self.opts = {
            "actor": torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr),
            "critic": torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr),
        }
        val_gen = torch.Generator().manual_seed(10_007 + cfg.seed)
        self.val_start, self.val_locs = sample_batch(val_gen, cfg.val_instances, 20)
        self.init_step: int | None = None
        self.clock0 = time.monotonic()

    def warm_start(self, init: str | Path) -> None:
        self.init_step = load_init(init, self.actor)

    def chunks(self, start: int) -> Iterator[tuple[int, int]]:
        return ((step, 1) for step in range(start, self.cfg.steps))

    def out_of_time(self) -> bool:
        return bool(self.cfg.time_budget_s) and time.monotonic() - self.clock0 > self.cfg.time_budget_s

    def checkpoint_due(self, done: int) -> bool:
        return done % self.cfg.checkpoint_every == 0

    def save_checkpoint(self, done: int) -> None:
        return None  # checkpoint.pt is the resume state itself

    def progress_metrics(self, rows: list[dict[str, Any]]) -> dict[str, Any]:
        val = rows[-1]["charts/val_length_n20"] if rows else ""
        return {"val_n20": round(float(val), 3) if val else None}

    def train_step(self, first: int, count: int) -> list[dict[str, Any]]:
        cfg, actor, critic, gen = self.cfg, self.actor, self.critic, self.gen
        step = first
        for opt, base in ((self.opts["actor"], cfg.actor_lr), (self.opts["critic"], cfg.critic_lr)):
            for group in opt.param_groups:
                group["lr"] = lr_at(base, cfg, step)
        n = int(torch.randint(cfg.n_min, cfg.n_max + 1, (1,), generator=gen))
        start, locs = sample_batch(gen, cfg.batch, n)
        if cfg.baseline == "samples":  # rows i*S .. i*S+S-1 are instance i
            start = start.repeat_interleave(cfg.samples, 0)
            locs = locs.repeat_interleave(cfg.samples, 0)
        closed = cfg.return_to_start

        actor.train()
        actions, log_prob, entropy = actor(start, locs, decode="sample", generator=gen, return_entropy=True)
        length = path_length(start, locs, actions, closed)

        critic_loss = None
        if cfg.baseline == "critic":
            value = critic(start, locs)
            critic_loss = torch.nn.functional.mse_loss(value, length.detach())
            baseline = value.detach()
        elif cfg.baseline == "samples":  # leave-one-out mean (Kool et al. 2019), no critic
            per = length.detach().view(cfg.batch, cfg.samples)
            baseline = ((per.sum(1, keepdim=True) - per) / (cfg.samples - 1)).reshape(-1)
        else:  # the critic is not trained in this mode (its CSV column stays empty)
            with torch.no_grad():
                actor.eval()
                greedy, _ = actor(start, locs, decode="greedy")
                baseline = path_length(start, locs, greedy, closed)
        # Minimising E[(L - b) · log π] is REINFORCE for reward -L.
        actor_loss = ((length.detach() - baseline) * log_prob).mean()
        if cfg.entropy_coef:
            actor_loss = actor_loss - cfg.entropy_coef * entropy.mean()

        self.opts["actor"].zero_grad()
        actor_loss.backward()
        grad_norm = torch.nn.utils.clip_grad_norm_(actor.parameters(), cfg.grad_clip)
        self.opts["actor"].step()
        if critic_loss is not None:
            self.opts["critic"].zero_grad()
            critic_loss.backward()
            torch.nn.utils.clip_grad_norm_(critic.parameters(), cfg.grad_clip)
            self.opts["critic"].step()
        step += 1
        self.wall = time.perf_counter() - self.t0

        val: float | None = None
        if step % cfg.val_every == 0 or step == cfg.steps:
            actor.eval()
            with torch.inference_mode():
                greedy, _ = actor(self.val_start, self.val_locs, decode="greedy")
                val = float(path_length(self.val_start, self.val_locs, greedy, closed).mean()) * cfg.map_size
        if not (step % cfg.log_every == 0 or val is not None):
            return []
        return [
            {
                "step": step,
                "n": n,
                "charts/avg_length": f"{float(length.mean()) * cfg.map_size:.5f}",
                "charts/val_length_n20": "" if val is None else f"{val:.5f}",
                "losses/actor": f"{actor_loss.item():.6g}",
                "losses/critic": "" if critic_loss is None else f"{critic_loss.item():.6g}",
                "charts/entropy": f"{entropy.mean().item():.4g}",
                "charts/lr": f"{lr_at(cfg.actor_lr, cfg, step - 1):.3g}",
                "charts/grad_norm": f"{float(grad_norm):.4g}",
                "charts/elapsed_s": f"{time.monotonic() - self.clock0:.1f}",
            }
        ]


def train(
    cfg: SequenceConfig,
    out: str | Path,
    *,
    resume: bool = False,
    export: str | Path | None = None,
    command: str | None = None,
    progress: bool = True,
    plot: bool = True,
    init: str | Path | None = None,
    stop: runfolder.StopRequest | None = None,
) -> dict:
    """Run (or resume) training (:class:`SequenceLoop`); return a summary dict (also stored next
    to ``export``).

    ``init``: start the actor from this exported policy instead of the seed's random weights
    (a fresh run otherwise: new optimizer state, step 0; ignored with ``resume``). A fresh run
    refuses a folder that already holds one (it used to delete its scalars.csv); ``resume``
    needs its checkpoint.pt.

    ``plot=False`` skips ``curve.png`` (matplotlib is the slowest part of a tiny run).
    ``stop``: as :func:`learned.three_layer.train.train` (the checkpoint is written at the step it stops
    after; the summary's ``interrupted`` names the signal).
    """
    out = Path(out)
    loop = SequenceLoop(
        cfg,
        out,
        resume=resume,
        progress=progress,
        command=command or "",
        init=None if resume else init,
        require_resume=resume,
        stop=stop,
    )
    res = loop.run()
    if plot:
        plot_curve(out / "scalars.csv", out / "curve.png")
    summary = {
        "command": command,
        "step": res["done"],
        "wall_s_this_invocation": round(res["run_s"], 1),
        "resumed": resume,
        "config": cfg.to_dict(),
        "run_dir": str(out),
        "interrupted": res["interrupted"],
    }
    if loop.init_step is not None:
        summary["init"] = {"policy": str(init), "step": loop.init_step}
    if export is not None:
        export = Path(export)
        save_policy(
            export, loop.actor, map_size=cfg.map_size, return_to_start=cfg.return_to_start, extra={"step": res["done"]}
        )
        write_atomic(export.with_suffix(".json"), json.dumps(summary, indent=2) + "\n")
    return summary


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
    """``mrta train`` for ``method = "sequence"`` configs (:func:`learned.kit.loop.cli`;
    ``--episodes`` sets the step count). The inference file is this module's ``--export``."""
    return cli(
        SequenceLoop,
        SequenceConfig,
        config=config,
        out=out,
        resume=resume,
        steps=steps,
        seed=seed,
        progress=progress,
        command=command,
        overrides=overrides,
        guard=guard,
        label="sequence ",
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m learned.three_layer.sequence.train", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--config", default="learned/configs/sequence/sequence.toml")
    parser.add_argument("--out", default="runs/sequence/main", help="run directory (checkpoint, CSV, PNG)")
    parser.add_argument("--export", default=None, help="write the inference policy file here")
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--init", default=None, help="start the actor from this exported policy (fine-tuning)")
    parser.add_argument("--steps", type=int, default=None, help="override config steps")
    parser.add_argument("--time-budget-s", type=float, default=None, help="override config time_budget_s")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        return _main(args, argv)
    except InputError as exc:  # bad input: one line, exit 2
        print(f"python -m learned.three_layer.sequence.train: error: {exc}", file=sys.stderr)
        return 2


def _main(args: argparse.Namespace, argv: list[str] | None) -> int:
    cfg = SequenceConfig.load(args.config)
    overrides = {k: v for k, v in (("steps", args.steps), ("time_budget_s", args.time_budget_s)) if v is not None}
    cfg = dataclasses.replace(cfg, **overrides)
    command = "python -m learned.three_layer.sequence.train " + " ".join(sys.argv[1:] if argv is None else argv)
    with runfolder.StopRequest() as stop:
        summary = train(
            cfg,
            args.out,
            resume=args.resume,
            export=args.export,
            command=command,
            progress=not args.no_progress,
            init=args.init,
            stop=stop,
        )
    print(json.dumps({k: summary[k] for k in ("step", "wall_s_this_invocation", "run_dir")}))
    if summary["interrupted"]:
        again = " ".join([*(sys.argv[1:] if argv is None else argv), *([] if args.resume else ["--resume"])])
        print(
            f"{runfolder.interrupted_line(stop, 'step', summary['step'], Path(args.out), 'checkpoint.pt')}; "
            f"resume with python -m learned.three_layer.sequence.train {again}",
            file=sys.stderr,
        )
        return stop.exit_status
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
