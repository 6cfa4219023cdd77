"""Behaviour cloning for ``nco``: teacher forcing on the label plans of
:mod:`learned.nco.labels` (PyVRP at 1000 iterations, ``milp`` optima for n <= 20).

**The canonical move order.** A label is a plan (one route per robot). It is replayed as moves
the construction of :mod:`learned.nco.construct` accepts, *one route at a time*: while a robot is
out on its route (deployed and not ended) the only label move is its next task, then its end;
between routes every robot whose label route is not yet built offers its first task, and when
none is left every live robot offers its end. So the order inside a route is the label's, the
order of the routes is left open: the loss is ``-log Σ π(move)`` over the label moves of the
state (one move inside a route, a set between routes), and the move taken is the label move the
policy likes best (argmax, detached). Ends are real moves: a route's end, and, once every label
route is built, the end of each robot still live (the ones the label leaves unused) are targets
like any task; an unused robot's end is never a target while label routes remain, so the policy
does not learn to end robots early (the construction ends robots with no open task on its own,
and such an end is not a move).

**Augmentation.** Each label is drawn with one of the 8 dihedral isometries of the positions
(:data:`learned.nco.features.DIHEDRAL`) and a random permutation of its robots (the plan's
routes permuted with them), so neither the map's orientation nor the robots' order can be
learned.

**Data.** The labels are read once (each instance regenerated from its seed and its plan checked
by the evaluator), split by seed into training labels and ``label_holdout`` held-out ones (the
largest seeds), and served in epochs: epoch ``e``'s order is a permutation drawn from
``(seed, e)``, cut into groups of ``8 × clone_batch`` labels, each group sorted by size and cut
into batches, so a batch pads little. Step ``s``'s batch depends only on ``(seed, s)`` and the
label file, so a resumed run sees what an uninterrupted one would.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mrta_opt.errors import InputError
from mrta_opt.instance import Instance
from learned.nco.construct import Construction, make_batch
from learned.nco.features import Encoded, encode
from learned.nco.model import NcoModel


@dataclass(frozen=True)
class Label:
    instance: Instance
    routes: tuple[tuple[int, ...], ...]
    deployed: np.ndarray | None
    seed: int
    objective: float


def read(path: str | Path) -> list[Label]:
    """The labels of ``path`` (folder, ``.jsonl`` or ``.jsonl.gz``), sorted by seed."""
    from learned.nco.labels import deployed, load_labels

    out = [
        Label(inst, tuple(tuple(r) for r in routes), deployed(rec), int(rec["seed"]), float(rec["objective"]))
        for inst, routes, rec in load_labels(path)
    ]
    if not out:
        raise InputError("labels", f"{path} holds no labels")
    return sorted(out, key=lambda lab: lab.seed)


def permute(enc: Encoded, perm: np.ndarray) -> Encoded:
    """``enc`` with its robots reordered: new robot ``i`` is old robot ``perm[i]``."""
    return dataclasses.replace(
        enc,
        robot=enc.robot[perm],
        capacity=enc.capacity[perm],
        activation=enc.activation[perm],
        leg_rt=enc.leg_rt[perm],
        len_rt=enc.len_rt[perm],
    )


class Data:
    """Training and held-out labels, and the deterministic batches of each step."""

    def __init__(self, labels: list[Label], holdout: int, batch: int, seed: int):
        if holdout >= len(labels):
            raise InputError("label_holdout", f"{holdout} held out of {len(labels)} labels leaves none to train on")
        self.train = labels[: len(labels) - holdout]
        self.holdout = labels[len(labels) - holdout :]
        self.batch, self.seed = min(batch, len(self.train)), seed
        self._epoch: tuple[int, list[np.ndarray]] | None = None

    def batches_per_epoch(self) -> int:
        return -(-len(self.train) // self.batch)

    def _batches(self, epoch: int) -> list[np.ndarray]:
        if self._epoch is None or self._epoch[0] != epoch:
            order = np.random.default_rng([self.seed, epoch, 0xB0C]).permutation(len(self.train))
            size = np.array([lab.instance.n * 1000 + lab.instance.m for lab in self.train])
            out: list[np.ndarray] = []
            group = 8 * self.batch
            for g in range(0, len(order), group):
                chunk = order[g : g + group]
                chunk = chunk[np.argsort(size[chunk], kind="stable")]
                out.extend(chunk[i : i + self.batch] for i in range(0, len(chunk), self.batch))
            perm = np.random.default_rng([self.seed, epoch, 0xBA7]).permutation(len(out))
            self._epoch = (epoch, [out[i] for i in perm])
        return self._epoch[1]

    def step(self, step: int) -> tuple[list[Label], int]:
        """The labels of training step ``step`` and its epoch."""
        per = self.batches_per_epoch()
        epoch = step // per
        return [self.train[i] for i in self._batches(epoch)[step % per]], epoch


def augmented(
    labels: list[Label], rng: np.random.Generator, augment: bool, permute_robots: bool
) -> tuple[list[Encoded], list[list[list[int]]]]:
    """Features and routes of ``labels``, each under a random isometry and robot order."""
    encs, plans = [], []
    for lab in labels:
        t = int(rng.integers(8)) if augment else 0
        enc = encode(lab.instance, deployed=lab.deployed, transform=t)
        perm = rng.permutation(lab.instance.m) if permute_robots else np.arange(lab.instance.m)
        encs.append(permute(enc, perm))
        plans.append([list(lab.routes[p]) for p in perm])
    return encs, plans


@dataclass
class Forced:
    loss: torch.Tensor  # mean over the label moves of -log Σ π(label moves)
    accuracy: float  # share of steps where the policy's argmax is a label move
    moves: int
    value: torch.Tensor  # [B] eq. 4 / V of the replayed plans (equals the labels')


def teacher_forced(
    model: NcoModel, encoded: list[Encoded], plans: list[list[list[int]]], device: torch.device | str = "cpu"
) -> Forced:
    """Replay ``plans`` in the canonical order (module docstring) and score the policy on it."""
    batch = make_batch(encoded).to(device)
    bsz, n, m = batch.sizes
    dev = batch.task.device
    longest = max(1, max(len(r) for p in plans for r in p))
    route = torch.full((bsz, m, longest + 1), n, dtype=torch.long)  # n = end after the last task
    length = torch.zeros(bsz, m, dtype=torch.long)
    for b, p in enumerate(plans):
        for robot, tasks in enumerate(p):
            if tasks:
                route[b, robot, : len(tasks)] = torch.tensor(tasks)
            length[b, robot] = len(tasks)
    route, length = route.to(dev), length.to(dev)
    has_route = length > 0
    ptr = torch.zeros(bsz, m, dtype=torch.long, device=dev)
    c = Construction(model, batch, 1)
    rows = torch.arange(bsz, device=dev)
    arange_m = torch.arange(m, device=dev)
    losses, hits, moves = [], 0, 0
    for _ in range(n + m + 1):
        if c.update():
            break
        logits = c.logits()  # [B, m(n+1)]
        live = ~c.ended
        nxt = route.gather(2, ptr.clamp(max=longest)[..., None])[..., 0]  # [B, m] task or n (end)
        out = c.used & live  # the robot out on its route
        between = ~out.any(-1, keepdim=True)
        unbuilt = has_route & (ptr == 0) & live  # label routes not started
        left = unbuilt.any(-1, keepdim=True)
        offer = live & (out | (between & left & unbuilt) | (between & ~left))  # ~left: every live robot ends
        target = torch.zeros(bsz, m, n + 1, dtype=torch.bool, device=dev)
        target[rows[:, None].expand(-1, m)[offer], arange_m[None, :].expand(bsz, -1)[offer], nxt[offer]] = True
        target = target.view(bsz, -1) & torch.isfinite(logits)
        act = ~c.done
        if bool((act & ~target.any(-1)).any()):
            raise InputError("labels", "a label plan is not a sequence of legal moves (inconsistent label)")
        safe = torch.where(act[:, None], target, torch.ones_like(target))  # done rows: loss 0, no NaN
        lse_all = torch.logsumexp(logits, -1)
        lse_t = torch.logsumexp(logits.masked_fill(~safe, float("-inf")), -1)
        losses.append(torch.where(act, lse_all - lse_t, torch.zeros((), device=dev)))
        with torch.no_grad():
            pick = logits.masked_fill(~safe, float("-inf")).argmax(-1)
            hits += int((target.gather(1, logits.argmax(-1, keepdim=True))[:, 0] & act).sum())
            moves += int(act.sum())
        r, j = c.apply(pick)
        took = (j >= 0) & (j < n)
        ptr[rows[took], r[took]] += 1
    loss = torch.stack(losses).sum() / max(moves, 1)
    return Forced(loss=loss, accuracy=hits / max(moves, 1), moves=moves, value=c.finish())


def holdout_metrics(
    model: NcoModel, labels: list[Label], device: torch.device | str, batch: int = 64
) -> dict[str, float]:
    """Teacher-forced loss and move accuracy on held-out labels (no augmentation)."""
    rng = np.random.default_rng(0)
    loss, acc, moves = 0.0, 0.0, 0
    with torch.no_grad():
        for i in range(0, len(labels), batch):
            part = sorted(labels[i : i + batch], key=lambda lab: (lab.instance.n, lab.instance.m))
            encs, plans = augmented(part, rng, False, False)
            f = teacher_forced(model, encs, plans, device)
            loss += float(f.loss) * f.moves
            acc += f.accuracy * f.moves
            moves += f.moves
    return {"holdout_loss": loss / max(moves, 1), "holdout_accuracy": acc / max(moves, 1)}


def step_rows(cfg: Any, data: Data, step: int) -> tuple[list[Encoded], list[list[list[int]]], dict[str, Any]]:
    """The augmented batch of cloning step ``step`` (deterministic in (seed, step))."""
    labels, epoch = data.step(step)
    rng = np.random.default_rng([cfg.seed, step, 0xC10])
    encs, plans = augmented(labels, rng, cfg.augment, cfg.permute_robots)
    info = {
        "family": "labels",
        "n": max(lab.instance.n for lab in labels),
        "m": max(lab.instance.m for lab in labels),
        "k": max(lab.instance.k for lab in labels),
        "closed": sum(lab.instance.return_to_start for lab in labels),
        "batch": len(labels),
        "epoch": epoch,
    }
    return encs, plans, info
