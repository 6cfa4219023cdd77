"""Train the Sequence Optimization pointer network with REINFORCE (Bello et al. 2016).

Reads top to bottom like a CleanRL script: config → seeding → networks → loop → logging.

    python -m learned.sequence.train --config learned/configs/sequence.toml \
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
import io
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import torch

from learned import runfolder
from learned.checkpoint import load_file, torch_load
from learned.progress import Progress
from learned.sequence.pointer import (PointerConfig, SequencePolicy, build, check_state,
                                      config_from_dict, path_length, save_policy)
from mrta_opt.errors import InputError
from mrta_opt.io import read_toml, write_atomic

TRAIN_FORMAT = "mrta-sequence-train/1"
SCALARS = ["step", "n", "charts/avg_length", "charts/val_length_n20", "losses/actor",
           "losses/critic", "charts/entropy", "charts/lr", "charts/grad_norm", "charts/elapsed_s"]


BASELINES = ("critic", "greedy", "samples")


@dataclass(frozen=True)
class TrainConfig:
    """Training settings. Paper values (Table 1) where it gives them; others from Bello et al."""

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
        if not 1 <= self.n_min <= self.n_max:
            raise InputError("n_min", f"need 1 <= n_min <= n_max, got {self.n_min}, {self.n_max}")
        if self.baseline not in BASELINES:
            raise InputError("baseline", f"expected one of {BASELINES}, got {self.baseline!r}")
        if self.baseline == "samples" and self.samples < 2:
            raise InputError("samples", f"the leave-one-out baseline needs >= 2 samples, got {self.samples}")
        for name in ("steps", "batch", "threads", "log_every", "val_every", "checkpoint_every",
                     "lr_decay_every"):
            if getattr(self, name) < 1:
                raise InputError(name, f"must be >= 1, got {getattr(self, name)}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> TrainConfig:
        data = dict(data)
        net = config_from_dict(data.pop("network", {}), "network")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise InputError("config", f"unknown training config fields {unknown}")
        return cls(network=net, **data)

    @classmethod
    def load(cls, path: str | Path) -> TrainConfig:
        return cls.from_dict(read_toml(path))  # (size-capped: --config /dev/zero is one line)


# Fields that may change between a run and its resumption without invalidating the state
# (changing entropy_coef turns the resumption into fine-tuning; the CSV keeps the history).
RESUMABLE = {"steps", "time_budget_s", "log_every", "val_every", "checkpoint_every", "threads",
             "entropy_coef"}  # a loss weight: changing it on resume is fine-tuning


def sample_batch(gen: torch.Generator, batch: int, n: int) -> tuple[torch.Tensor, torch.Tensor]:
    """start: ``[batch, 2]``, locs: ``[batch, n, 2]``, uniform on the unit square."""
    return torch.rand(batch, 2, generator=gen), torch.rand(batch, n, 2, generator=gen)


def lr_at(base: float, cfg: TrainConfig, step: int) -> float:
    return base * cfg.lr_decay ** (step // cfg.lr_decay_every)


def save_training(path: Path, cfg: TrainConfig, step: int, actor, critic, actor_opt, critic_opt,
                  gen: torch.Generator) -> None:
    buf = io.BytesIO()
    torch.save({"format": TRAIN_FORMAT, "config": cfg.to_dict(), "step": step,
                "actor": actor.state_dict(), "critic": critic.state_dict(),
                "actor_opt": actor_opt.state_dict(), "critic_opt": critic_opt.state_dict(),
                "generator": gen.get_state()}, buf)
    write_atomic(path, buf.getvalue())


def load_training(path: Path, cfg: TrainConfig, actor, critic, actor_opt, critic_opt,
                  gen: torch.Generator) -> int:
    """Restore a training checkpoint into the given objects; return its step.

    Raises InputError naming the field if the stored config differs from ``cfg`` in anything
    but :data:`RESUMABLE`, or if a tensor's shape does not match.
    """
    data = load_file(path)  # (one CheckpointError line for a missing or unreadable file)
    if not isinstance(data, dict) or data.get("format") != TRAIN_FORMAT:
        raise InputError(str(path), f"not a {TRAIN_FORMAT} checkpoint")
    stored, wanted = data["config"], cfg.to_dict()
    diff = sorted(k for k in wanted if k not in RESUMABLE and stored.get(k) != wanted[k])
    if diff:
        raise InputError(str(path), "checkpoint config differs in " + ", ".join(
            f"{k} (checkpoint {stored.get(k)!r}, config {wanted[k]!r})" for k in diff))
    check_state(actor, data["actor"], f"{path}: actor")
    check_state(critic, data["critic"], f"{path}: critic")
    actor_opt.load_state_dict(data["actor_opt"])
    critic_opt.load_state_dict(data["critic_opt"])
    gen.set_state(data["generator"])
    return int(data["step"])


def plot_curve(csv_path: Path, png_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = runfolder.read_rows(csv_path, "step")
    steps = [int(r["step"]) for r in rows]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    val = [(int(r["step"]), float(r["charts/val_length_n20"])) for r in rows
           if r["charts/val_length_n20"]]
    axes[0].plot(steps, [float(r["charts/avg_length"]) / math.sqrt(max(int(r["n"]), 1))
                         for r in rows], lw=0.6)
    axes[0].set_title("sampled length / sqrt(n) (map units)")
    if val:
        axes[1].plot(*zip(*val), marker=".")
    axes[1].set_title("greedy length, fixed n=20 validation set (map units)")
    critic = [(int(r["step"]), float(r["losses/critic"])) for r in rows if r["losses/critic"]]
    if critic:
        axes[2].plot(*zip(*critic), lw=0.6)
        axes[2].set_yscale("log")
        axes[2].set_title("losses/critic (MSE)")
    else:
        axes[2].plot(steps, [float(r["losses/actor"]) for r in rows], lw=0.6)
        axes[2].set_title("losses/actor")
    for ax in axes:
        ax.set_xlabel("step")
    # tight_layout costs seconds on this box; fixed margins do.
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.15, top=0.9, wspace=0.25)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    write_atomic(png_path, buf.getvalue())


def load_init(path: str | Path, actor) -> int:
    """Copy actor weights from an exported policy file (:func:`pointer.save_policy`) into
    ``actor`` (fine-tuning start); the network configs must match. Returns the step it had."""
    policy = SequencePolicy.load(path, expected=actor.config)
    actor.load_state_dict(policy.network.state_dict())
    data = torch_load(path)
    return int(data.get("step", 0))


def train(cfg: TrainConfig, out: str | Path, *, resume: bool = False, export: str | Path | None = None,
          command: str | None = None, progress: bool = True, plot: bool = True,
          init: str | Path | None = None, stop: runfolder.StopRequest | None = None) -> dict:
    """Run (or resume) training; return a summary dict (also stored next to ``export``).

    ``init``: start the actor from this exported policy instead of the seed's random weights
    (a fresh run otherwise: new optimizer state, step 0; ignored with ``resume``). A fresh run
    refuses a folder that already holds one (it used to delete its scalars.csv).

    ``plot=False`` skips ``curve.png`` (matplotlib is the slowest part of a tiny run).
    ``stop``: as :func:`learned.train.train` (the checkpoint is written at the step it stops
    after; the summary's ``interrupted`` names the signal).
    """
    out = Path(out)
    if not resume:
        runfolder.check_fresh(out)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path, csv_path = out / "checkpoint.pt", out / "scalars.csv"
    torch.set_num_threads(cfg.threads)

    # Seeding: parameters from cfg.seed, data/actions from one generator (no global RNG).
    actor, critic = build(cfg.network, cfg.seed)
    actor_opt = torch.optim.Adam(actor.parameters(), lr=cfg.actor_lr)
    critic_opt = torch.optim.Adam(critic.parameters(), lr=cfg.critic_lr)
    gen = torch.Generator().manual_seed(cfg.seed + 1)
    val_gen = torch.Generator().manual_seed(10_007 + cfg.seed)
    val_start, val_locs = sample_batch(val_gen, cfg.val_instances, 20)

    step = 0
    init_step = None
    if init is not None and not resume:
        init_step = load_init(init, actor)
    if resume:
        if not ckpt_path.is_file():
            raise InputError(str(ckpt_path), "no checkpoint to resume from")
        step = load_training(ckpt_path, cfg, actor, critic, actor_opt, critic_opt, gen)
        runfolder.truncate_rows(csv_path, "step", step)  # rows after the checkpoint are redone

    closed = cfg.return_to_start
    t0 = time.monotonic()
    bar = Progress(cfg.steps, step, unit="step", label="sequence", enabled=progress)
    interrupted = None
    while step < cfg.steps:
        if cfg.time_budget_s and time.monotonic() - t0 > cfg.time_budget_s:
            break
        for opt, base in ((actor_opt, cfg.actor_lr), (critic_opt, cfg.critic_lr)):
            for group in opt.param_groups:
                group["lr"] = lr_at(base, cfg, step)
        n = int(torch.randint(cfg.n_min, cfg.n_max + 1, (1,), generator=gen))
        start, locs = sample_batch(gen, cfg.batch, n)
        if cfg.baseline == "samples":  # rows i*S .. i*S+S-1 are instance i
            start = start.repeat_interleave(cfg.samples, 0)
            locs = locs.repeat_interleave(cfg.samples, 0)

        actor.train()
        actions, log_prob, entropy = actor(start, locs, decode="sample", generator=gen,
                                           return_entropy=True)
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

        actor_opt.zero_grad()
        actor_loss.backward()
        grad_norm = torch.nn.utils.clip_grad_norm_(actor.parameters(), cfg.grad_clip)
        actor_opt.step()
        if critic_loss is not None:
            critic_opt.zero_grad()
            critic_loss.backward()
            torch.nn.utils.clip_grad_norm_(critic.parameters(), cfg.grad_clip)
            critic_opt.step()
        step += 1

        val: float | None = None
        if step % cfg.val_every == 0 or step == cfg.steps:
            actor.eval()
            with torch.inference_mode():
                greedy, _ = actor(val_start, val_locs, decode="greedy")
                val = float(path_length(val_start, val_locs, greedy, closed).mean()) * cfg.map_size
        bar.update(1, val_n20=None if val is None else round(val, 3))
        if step % cfg.log_every == 0 or val is not None:
            runfolder.append_row(csv_path, SCALARS, {"step": step, "n": n,
                             "charts/avg_length": f"{float(length.mean()) * cfg.map_size:.5f}",
                             "charts/val_length_n20": "" if val is None else f"{val:.5f}",
                             "losses/actor": f"{actor_loss.item():.6g}",
                             "losses/critic": "" if critic_loss is None else f"{critic_loss.item():.6g}",
                             "charts/entropy": f"{entropy.mean().item():.4g}",
                             "charts/lr": f"{lr_at(cfg.actor_lr, cfg, step - 1):.3g}",
                             "charts/grad_norm": f"{float(grad_norm):.4g}",
                             "charts/elapsed_s": f"{time.monotonic() - t0:.1f}"})
        if step % cfg.checkpoint_every == 0:
            save_training(ckpt_path, cfg, step, actor, critic, actor_opt, critic_opt, gen)
        if stop and step < cfg.steps:
            interrupted = stop.name
            break
    bar.close()
    save_training(ckpt_path, cfg, step, actor, critic, actor_opt, critic_opt, gen)
    if plot:
        plot_curve(csv_path, out / "curve.png")

    summary = {"command": command, "step": step, "wall_s_this_invocation": round(time.monotonic() - t0, 1),
               "resumed": resume, "config": cfg.to_dict(), "run_dir": str(out), "interrupted": interrupted}
    if init_step is not None:
        summary["init"] = {"policy": str(init), "step": init_step}
    if export is not None:
        export = Path(export)
        save_policy(export, actor, map_size=cfg.map_size, return_to_start=cfg.return_to_start,
                    extra={"step": step})
        write_atomic(export.with_suffix(".json"), json.dumps(summary, indent=2) + "\n")
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m learned.sequence.train", description=__doc__.split("\n")[0])
    parser.add_argument("--config", default="learned/configs/sequence.toml")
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
        print(f"python -m learned.sequence.train: error: {exc}", file=sys.stderr)
        return 2


def _main(args: argparse.Namespace, argv: list[str] | None) -> int:
    cfg = TrainConfig.load(args.config)
    overrides = {k: v for k, v in (("steps", args.steps), ("time_budget_s", args.time_budget_s)) if v is not None}
    cfg = dataclasses.replace(cfg, **overrides)
    command = "python -m learned.sequence.train " + " ".join(sys.argv[1:] if argv is None else argv)
    with runfolder.StopRequest() as stop:
        summary = train(cfg, args.out, resume=args.resume, export=args.export, command=command,
                        progress=not args.no_progress, init=args.init, stop=stop)
    print(json.dumps({k: summary[k] for k in ("step", "wall_s_this_invocation", "run_dir")}))
    if summary["interrupted"]:
        again = " ".join([*(sys.argv[1:] if argv is None else argv), *([] if args.resume else ["--resume"])])
        print(f"{runfolder.interrupted_line(stop, 'step', summary['step'], Path(args.out), 'checkpoint.pt')}; "
              f"resume with python -m learned.sequence.train {again}", file=sys.stderr)
        return stop.exit_status
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
