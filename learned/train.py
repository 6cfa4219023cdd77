"""Train the Global Allocation and Individual Selection layers with discrete SAC (CleanRL
style: read top to bottom — config, seeding, networks, loop, logging).

Static (Env A, ``env = "static"``): each episode is one allocation round on a fresh
``paper-static`` instance — one global decision with reward eq. 13 (bandit critic), plus
the Individual Selection transitions of every robot (reward eq. 12 per robot).
Dynamic (Env B, ``env = "dynamic"``): each episode is a simulator run on a fresh
``paper-dynamic`` instance; every round is one global decision, stored with its next
round's state for the "td" critic (r + γ·V(next), target networks, τ).

Outputs in ``out``: ``metrics.csv`` (``charts/…`` and ``losses/…`` per episode),
``eval.csv`` (held-out greedy return), ``curve.png``, ``checkpoint.pt`` (networks + config:
what the plugin loads), ``resume.pt`` (optimisers, replay buffers, RNG states).
"""

from __future__ import annotations

import csv
import io
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from mrta_opt.dynamic.simulator import Simulator
from mrta_opt.evaluator import evaluate_indices
from mrta_opt.io import write_atomic
from learned import checkpoint
from learned.config import TrainConfig
from learned.episodes import (Decision, empty_item, eval_instances, sample_instance, snapshot_decision,
                              static_decision)
from learned.evaluate import evaluate_static
from learned.individual_selection import rollout
from learned.policy import ThreeLayerPolicy, pools_of, selection_state
from learned.sac import (ReplayBuffer, global_actor_loss, global_critic_loss, selection_actor_loss,
                         selection_critic_loss, soft_update)
from learned.sequencing import InsertionSequencer

METRICS = ("episode", "charts/episode_return", "charts/global_reward", "charts/dis_cost", "charts/tasks_done",
           "charts/robots_used", "charts/rounds", "charts/entropy", "charts/selection_entropy",
           "losses/global_critic", "losses/global_actor", "losses/selection_critic", "losses/selection_actor",
           "charts/wall_s")
EVAL_METRICS = ("episode", "eval/objective_greedy", "eval/dis_cost_greedy", "eval/tasks_done_greedy")


@torch.no_grad()
def act(nets, d: Decision, cfg: TrainConfig, gen: torch.Generator) -> tuple[torch.Tensor, list[list[int]], list]:
    """Sample a global assignment ``[n]`` and each robot's selection; returns (assignment,
    selected task indices per robot, Individual Selection transitions)."""
    m, n = len(d.robots), len(d.tasks)
    logits = nets["actor"](d.robots[None], d.tasks[None], torch.ones(1, m, dtype=torch.bool),
                           torch.ones(1, n, dtype=torch.bool))[0]
    assign = torch.multinomial(torch.softmax(logits, -1), 1, generator=gen).squeeze(-1)
    pools = pools_of(assign.numpy(), m)
    state = selection_state(d.robots, d.tasks, pools, cfg.k, d.space)
    picks, trans = rollout(nets["selector"], state, greedy=False, allow_stop=cfg.allow_stop, generator=gen,
                           record=True)
    return assign, [[pools[i][s] for s in picks[i]] for i in range(m)], trans


def update(nets, opts, gbuf: ReplayBuffer, sbuf: ReplayBuffer, cfg: TrainConfig,
           rng: np.random.Generator) -> dict[str, float]:
    """One gradient step per layer (when its buffer holds a batch); returns the losses."""
    out: dict[str, float] = {}
    if len(gbuf) >= cfg.batch_size:
        batch = gbuf.sample(cfg.batch_size, rng)
        targets = (nets["actor"], nets["critic_target"], nets["mixer_target"]) if cfg.critic_mode == "td" else None
        loss = global_critic_loss(nets["critic"], nets["mixer"], batch, gamma=cfg.gamma, alpha=cfg.alpha,
                                  targets=targets)
        opts["critic"].zero_grad()
        loss.backward()
        opts["critic"].step()
        out["losses/global_critic"] = loss.item()
        a_loss, h = global_actor_loss(nets["actor"], nets["critic"], nets["mixer"], batch, alpha=cfg.alpha)
        opts["actor"].zero_grad()
        a_loss.backward()
        opts["actor"].step()
        out["losses/global_actor"], out["charts/entropy"] = a_loss.item(), h.item()
        if cfg.critic_mode == "td":
            soft_update(nets["critic_target"], nets["critic"], cfg.tau)
            soft_update(nets["mixer_target"], nets["mixer"], cfg.tau)
    if len(sbuf) >= cfg.batch_size:
        batch = sbuf.sample(cfg.batch_size, rng)
        loss = selection_critic_loss(nets["selection_critic"], nets["selection_target"], nets["selector"], batch,
                                     gamma=cfg.gamma, alpha=cfg.alpha, allow_stop=cfg.allow_stop)
        opts["selection_critic"].zero_grad()
        loss.backward()
        opts["selection_critic"].step()
        a_loss, h = selection_actor_loss(nets["selector"], nets["selection_critic"], batch, alpha=cfg.alpha,
                                         allow_stop=cfg.allow_stop)
        opts["selector"].zero_grad()
        a_loss.backward()
        opts["selector"].step()
        soft_update(nets["selection_target"], nets["selection_critic"], cfg.tau)
        out.update({"losses/selection_critic": loss.item(), "losses/selection_actor": a_loss.item(),
                    "charts/selection_entropy": h.item()})
    return out


def round_reward(d: Decision, selected: list[list[int]], k: int) -> float:
    """Eq. 13 in normalised units: Σ over robots that selected tasks of (Σ r_j − c_i) (c_i is
    0 in the features of a robot already deployed). Equals the sum of the eq.-12 selection
    rewards; the distance-aware selection's leg charges are not part of it."""
    return float(sum(float(d.tasks[sel, k].sum()) - float(d.robots[i, k])
                     for i, sel in enumerate(selected) if sel))


def static_episode(nets, cfg, rng, gen, gbuf, sbuf, sequencer) -> dict[str, float]:
    inst = sample_instance(cfg, rng)
    d = static_decision(inst, cfg)
    assign, selected, trans = act(nets, d, cfg, gen)
    routes = [sequencer_order(sequencer, inst.robot_pos[i], inst.task_pos, sel) for i, sel in enumerate(selected)]
    ev = evaluate_indices(inst, routes)
    reward = round_reward(d, selected, cfg.k)
    if cfg.global_reward == "eq4":
        reward -= ev.distance_cost / d.value_scale
    gbuf.add({**d.item(), "action": assign, "reward": torch.tensor(reward), **empty_item(cfg),
              "done": torch.tensor(1.0)})
    for t in trans:
        sbuf.add(t)
    return {"charts/episode_return": ev.objective, "charts/global_reward": reward * d.value_scale,
            "charts/dis_cost": ev.distance_cost, "charts/tasks_done": ev.tasks_served,
            "charts/robots_used": ev.robots_used, "charts/rounds": 1}


def dynamic_episode(nets, cfg, rng, gen, gbuf, sbuf, sequencer) -> dict[str, float]:
    inst = sample_instance(cfg, rng)
    sim = Simulator(inst, seed=int(rng.integers(0, 2**31)))
    snap = sim.reset()
    total, pending = 0.0, None
    while snap is not None:
        d = snapshot_decision(snap, cfg)
        if pending is not None:  # the previous round's transition now has its next state
            gbuf.add({**pending, **d.item("next_"), "done": torch.tensor(0.0)})
        assign, selected, trans = act(nets, d, cfg, gen)
        txy = snap.task_positions()
        alloc = {}
        dist = 0.0
        for i, sel in enumerate(selected):
            if sel:
                start = np.asarray(snap.robots[i].position, float)
                order = sequencer_order(sequencer, start, txy, sel)
                alloc[snap.robots[i].id] = [snap.tasks[j].id for j in order]
                pts = np.vstack([start[None], txy[order]])
                dist += float(np.sqrt(((pts[1:] - pts[:-1]) ** 2).sum(-1)).sum())
        reward = round_reward(d, selected, cfg.k)
        if cfg.global_reward == "eq4":
            reward -= snap.distance_cost * dist / d.value_scale
        total += reward * d.value_scale
        pending = {**d.item(), "action": assign, "reward": torch.tensor(reward)}
        for t in trans:
            sbuf.add(t)
        snap = sim.step(alloc)
    if pending is not None:
        gbuf.add({**pending, **empty_item(cfg), "done": torch.tensor(1.0)})
    m = sim.metrics()
    return {"charts/episode_return": m["return"], "charts/global_reward": total,
            "charts/dis_cost": m["distance_cost"], "charts/tasks_done": m["tasks_completed"],
            "charts/robots_used": m["robots_deployed"], "charts/rounds": m["rounds"]}


def sequencer_order(sequencer, start, task_xy, sel: list[int]) -> list[int]:
    return sel if len(sel) <= 1 else [sel[x] for x in sequencer.order(start, task_xy[sel])]


def make_policy(nets, cfg: TrainConfig) -> ThreeLayerPolicy:
    return ThreeLayerPolicy(nets["actor"], nets["selector"], k=cfg.k, use_position=cfg.use_position,
                            allow_stop=cfg.allow_stop, sequencer=InsertionSequencer(),
                            selection_distance=cfg.selection_distance)


def run_eval(nets, cfg: TrainConfig, instances) -> dict[str, float]:
    if cfg.env == "dynamic":
        from mrta_opt.dynamic.simulator import simulate

        recs = [simulate(inst, make_policy(nets, cfg), seed=s) for s, inst in enumerate(instances)]
        res = {"eval/objective_greedy": statistics.fmean(r.return_ for r in recs),
               "eval/dis_cost_greedy": statistics.fmean(r.distance_cost for r in recs),
               "eval/tasks_done_greedy": statistics.fmean(r.tasks_completed for r in recs)}
    else:
        r = evaluate_static(make_policy(nets, cfg), instances, mode="greedy")
        res = {"eval/objective_greedy": r["objective_mean"], "eval/dis_cost_greedy": r["dis_cost_mean"],
               "eval/tasks_done_greedy": r["tasks_done_mean"]}
    for name in ("actor", "selector"):
        nets[name].train()
    return res


def write_csv(path: Path, columns, rows: list[dict[str, Any]]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({c: r.get(c, "") for c in columns})
    write_atomic(path, buf.getvalue())


def read_csv(path: Path, upto: int) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    with path.open(newline="", encoding="utf-8") as fh:
        return [r for r in csv.DictReader(fh) if int(r["episode"]) < upto]


def plot(out: Path, rows: list[dict[str, Any]], evals: list[dict[str, Any]], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def series(rs, key):
        pts = [(int(r["episode"]), float(r[key])) for r in rs if r.get(key) not in ("", None)]
        return np.array(pts).reshape(-1, 2)

    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for ax, key, label in ((axes[0], "charts/episode_return", "episode return (eq. 4)"),
                           (axes[1], "charts/global_reward", "global reward (eq. 13, or eq. 4 if so configured)"),
                           (axes[2], "losses/global_critic", "global critic loss")):
        s = series(rows, key)
        if len(s):
            ax.plot(s[:, 0], s[:, 1], alpha=0.3, lw=0.8, label=label)
            w = max(1, min(50, len(s) // 10))
            if len(s) >= w:
                ax.plot(s[w - 1:, 0], np.convolve(s[:, 1], np.ones(w) / w, "valid"), lw=2, label=f"{w}-episode mean")
        ax.set_xlabel("episode")
        ax.set_title(label)
    e = series(evals, "eval/objective_greedy")
    if len(e):
        axes[0].plot(e[:, 0], e[:, 1], "o-", color="k", label="held-out greedy (eq. 4)")
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    write_atomic(out, buf.getvalue())


#: What resume.pt holds (written by train's save_all).
RESUME_KEYS = ("config", "episode", "wall_s", "networks", "optimizers", "global_buffer", "selection_buffer",
               "rng", "torch_rng")


def _resume(path: Path, cfg: TrainConfig, nets, opts, gbuf, sbuf, rng, gen) -> tuple[int, float]:
    """Restore a run from resume.pt; a file that is not one is a CheckpointError (one line)."""
    state = checkpoint.load_file(path)
    if not isinstance(state, dict):
        raise checkpoint.CheckpointError(str(path), f"expected a resume state, got {type(state).__name__}")
    missing = [k for k in RESUME_KEYS if k not in state]
    if missing:
        raise checkpoint.CheckpointError(f"{path}:{missing[0]}", "missing")
    try:
        saved = TrainConfig.from_dict(json.loads(state["config"]), source=f"{path}:config")
    except (TypeError, ValueError) as exc:  # InputError included
        raise checkpoint.CheckpointError(f"{path}:config", str(exc)[:300]) from None
    if saved.replace(episodes=cfg.episodes) != cfg:
        raise checkpoint.CheckpointError(str(path), "was written with a different config "
                                         "(only `episodes` may change on resume)")
    if not isinstance(state["networks"], dict) or set(state["networks"]) != set(nets):
        raise checkpoint.CheckpointError(f"{path}:networks", f"expected the networks {sorted(nets)}")
    for name, sd in state["networks"].items():
        checkpoint.check_state(nets[name], sd, f"{path}:networks.{name}")
    episode, wall = state["episode"], state["wall_s"]
    if isinstance(episode, bool) or not isinstance(episode, int) or episode < 0:
        raise checkpoint.CheckpointError(f"{path}:episode", f"expected an integer >= 0, got {episode!r}"[:200])
    if isinstance(wall, bool) or not isinstance(wall, (int, float)) or not 0 <= wall < float("inf"):
        raise checkpoint.CheckpointError(f"{path}:wall_s", f"expected seconds >= 0, got {wall!r}"[:200])
    try:
        for name, sd in state["networks"].items():
            nets[name].load_state_dict(sd)
        for name, sd in state["optimizers"].items():
            opts[name].load_state_dict(sd)
        gbuf.load_state_dict(state["global_buffer"])
        sbuf.load_state_dict(state["selection_buffer"])
        rng.bit_generator.state = json.loads(state["rng"])
        gen.set_state(state["torch_rng"])
    except Exception as exc:  # optimiser, buffer or RNG state of the wrong form
        raise checkpoint.CheckpointError(str(path), f"cannot resume from it ({checkpoint._why(exc)})") from None
    return episode, float(wall)


def train(cfg: TrainConfig, out: str | Path, *, resume: bool = False, progress: bool = True,
          command: str = "") -> dict[str, Any]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.threads)
    # --- seeding: every random draw comes from these two generators
    rng = np.random.default_rng(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    # --- networks and optimisers (Adam; Table 1 learning rates)
    nets = checkpoint.build_networks(cfg, seed=cfg.seed)
    opts = {
        "actor": torch.optim.Adam(nets["actor"].parameters(), lr=cfg.actor_lr),
        "critic": torch.optim.Adam([{"params": nets["critic"].parameters(), "lr": cfg.critic_lr},
                                    {"params": nets["mixer"].parameters(), "lr": cfg.mixer_lr}]),
        "selector": torch.optim.Adam(nets["selector"].parameters(), lr=cfg.selection_actor_lr),
        "selection_critic": torch.optim.Adam(nets["selection_critic"].parameters(), lr=cfg.selection_critic_lr),
    }
    gbuf, sbuf = ReplayBuffer(cfg.buffer_size), ReplayBuffer(cfg.selection_buffer_size)
    start, wall0 = 0, 0.0
    if resume and (out / "resume.pt").is_file():
        start, wall0 = _resume(out / "resume.pt", cfg, nets, opts, gbuf, sbuf, rng, gen)
    rows = read_csv(out / "metrics.csv", start) if start else []
    evals = read_csv(out / "eval.csv", start + 1) if start else []
    held_out = eval_instances(cfg) if cfg.eval_every else []
    sequencer = InsertionSequencer()  # training needs the Sequence layer only for logging eq. 4
    episode_fn = dynamic_episode if cfg.env == "dynamic" else static_episode

    def save_all(episode: int) -> None:
        checkpoint.save(out / "checkpoint.pt", cfg, nets, episode)
        buf = io.BytesIO()
        torch.save({"config": json.dumps(cfg.to_dict()), "episode": episode, "wall_s": wall,
                    "networks": {k: v.state_dict() for k, v in nets.items()},
                    "optimizers": {k: v.state_dict() for k, v in opts.items()},
                    "global_buffer": gbuf.state_dict(), "selection_buffer": sbuf.state_dict(),
                    "rng": json.dumps(rng.bit_generator.state), "torch_rng": gen.get_state()}, buf)
        write_atomic(out / "resume.pt", buf.getvalue())
        write_csv(out / "metrics.csv", METRICS, rows)
        write_csv(out / "eval.csv", EVAL_METRICS, evals)
        plot(out / "curve.png", rows, evals, f"{cfg.env} ({cfg.family}), seed {cfg.seed}")
        meta = {"command": command, "episodes_done": episode, "wall_s": round(wall, 1), "config": cfg.to_dict()}
        write_atomic(out / "run.json", json.dumps(meta, indent=1) + "\n")

    # --- the loop
    t0 = time.perf_counter() - wall0
    wall = wall0
    bar = tqdm(range(start, cfg.episodes), initial=start, total=cfg.episodes, disable=not progress,
               mininterval=5.0, file=sys.stderr)
    for episode in bar:
        row: dict[str, Any] = {"episode": episode}
        row.update(episode_fn(nets, cfg, rng, gen, gbuf, sbuf, sequencer))
        losses: dict[str, list[float]] = {}
        for _ in range(cfg.updates_per_episode):
            for key, v in update(nets, opts, gbuf, sbuf, cfg, rng).items():
                losses.setdefault(key, []).append(v)
        row.update({k: statistics.fmean(v) for k, v in losses.items()})
        wall = time.perf_counter() - t0
        row["charts/wall_s"] = round(wall, 2)
        rows.append(row)
        if cfg.eval_every and ((episode + 1) % cfg.eval_every == 0 or episode + 1 == cfg.episodes):
            evals.append({"episode": episode + 1, **run_eval(nets, cfg, held_out)})
            bar.set_postfix(eval=f"{evals[-1]['eval/objective_greedy']:.1f}")
        if (episode + 1) % cfg.checkpoint_every == 0 or episode + 1 == cfg.episodes:
            save_all(episode + 1)
    bar.close()
    if start >= cfg.episodes and not (out / "checkpoint.pt").is_file():
        save_all(start)
    return {"episodes": cfg.episodes, "started_at": start, "wall_s": wall,
            "last_eval": evals[-1] if evals else None}


def cli_train(*, config: str, out: str, resume: bool, steps: int | None, seed: int | None, progress: bool,
              command: str) -> str:
    """``mrta train`` for the three-layer configs (entry point ``three-layer`` of the
    ``mrta_opt.trainers`` group); returns the summary line."""
    cfg = TrainConfig.from_toml(config)
    overrides = {k: v for k, v in (("episodes", steps), ("seed", seed)) if v is not None}
    if overrides:
        cfg = TrainConfig.from_dict({**cfg.to_dict(), **overrides}, source="--episodes/--seed")
    res = train(cfg, out, resume=resume, progress=progress, command=command)
    ev = res["last_eval"]
    tail = f", held-out greedy objective {ev['eval/objective_greedy']:.2f}" if ev else ""
    return (f"trained {res['episodes'] - res['started_at']} episodes ({res['started_at']} -> {res['episodes']}) "
            f"in {res['wall_s']:.0f}s{tail} -> {out}/checkpoint.pt")
