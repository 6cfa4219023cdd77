"""``nco`` as ``mrta_opt`` solvers (entry points ``nco`` and ``nco+ls``) and as the simulator
policy ``nco`` (re-encodes the residual instance of every round).

Inference modes, all judged by the one evaluator (the best plan wins):
- greedy (default): one argmax rollout;
- ``augment = 8``: the 8 dihedral isometries of the positions, one greedy rollout each (POMO);
- ``starts = S``: per isometry, S greedy rollouts from the S most likely distinct first moves;
- ``samples = N``: per isometry, N sampled rollouts besides the greedy ones (seeded).
The packaged checkpoint is ``learned/checkpoints/nco.pt``; ``params.checkpoint`` picks another.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from mrta_opt.errors import InputError
from mrta_opt.evaluator import objective, route_value
from mrta_opt.instance import Instance
from mrta_opt.solvers.base import make_params
from learned.kit.solver import LEARNED_EXTRA, REQUIRES, PolicySolver, cached_loader

CHECKPOINT = Path(__file__).resolve().parent.parent / "checkpoints" / "nco.pt"
#: Encoder seconds per task² and augmentation (full attention: 1.8 s at n = 1 000 on the shared
#: 2-core box); above half the time left, :func:`plan` does not start it.
ENCODE_S_PER_TASK2 = 2e-6
#: bounds on the inference params (rollouts per solve stay below a few thousand)
MAX_AUGMENT, MAX_STARTS, MAX_SAMPLES = 8, 64, 1024


@dataclass(frozen=True)
class NcoParams:
    #: dihedral isometries of the positions decoded (1 = none, 8 = all; POMO's ×8 augmentation)
    augment: int = 1
    #: greedy rollouts per isometry from the most likely distinct first moves (POMO multi-start)
    starts: int = 1
    #: sampled rollouts per isometry, besides the greedy ones (seeded by the solve's seed)
    samples: int = 0
    #: checkpoint path; empty = the packaged learned/checkpoints/nco.pt
    checkpoint: str = ""

    def __post_init__(self) -> None:
        for name, lo, hi in (("augment", 1, MAX_AUGMENT), ("starts", 1, MAX_STARTS), ("samples", 0, MAX_SAMPLES)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise InputError(f"params.{name}", f"expected an integer in [{lo}, {hi}], got {v!r}")
        if not isinstance(self.checkpoint, str):
            raise InputError("params.checkpoint", "expected a path (string)")


def load(path: str | Path = ""):
    """``(model, decoder weights)`` of a checkpoint, cached per file version."""
    p = Path(path) if str(path) else CHECKPOINT
    if not p.is_file():
        raise InputError(
            "params.checkpoint",
            f"{p} not found; train one with `mrta train --config learned/configs/nco/nco.toml --out runs/nco`",
        )
    return _load(p)


def _build(path: str):
    from learned.nco import checkpoint
    from learned.nco.infer import DecoderWeights, decode, encode_many, first_logits
    from mrta_opt.generate import generate

    _, model, _ = checkpoint.load(path)
    weights = DecoderWeights.of(model)
    # warm-up: torch's first forward and the compiled decoder's first calls (compilation, or
    # reading numba's disk cache) pay one-off set-up; pay it at load, not in the first solve
    inst = generate("uniform", n=8, m=3, seed=0)
    enc, pre = encode_many(model, inst, [0])
    decode(enc, pre, weights, which=np.zeros(1, int), sample=np.zeros(1, bool))
    decode(enc, pre, weights, which=np.zeros(1, int), sample=np.zeros(1, bool), deadline=time.perf_counter() + 60.0)
    decode(enc, pre, weights, which=np.zeros(1, int), sample=np.ones(1, bool), rng=np.random.default_rng(0))
    first_logits(enc, pre, weights)
    return model, weights


_load = cached_loader(_build, maxsize=4)


def encode_estimate(instance: Instance, params: NcoParams) -> float:
    """Seconds the encoder is expected to take (:data:`ENCODE_S_PER_TASK2` × augmentations × n²)."""
    return ENCODE_S_PER_TASK2 * params.augment * float(instance.n) ** 2


def plan(
    instance: Instance, params: NcoParams, seed: int, deadline: float | None = None, deployed: np.ndarray | None = None
) -> tuple[list[list[int]] | None, dict[str, Any]]:
    """The best plan (by the evaluator) over the rollouts ``params`` asks for; ``None`` when
    the encoder (full attention, which cannot stop half-way) is expected to outrun half the
    time to ``deadline`` (:func:`encode_estimate`); ``info["stopped"] = "time_limit"`` when the
    deadline cut the decoding (unfinished rollouts lose their robots that are not worth their
    cost)."""
    from learned.nco.infer import decode, encode_many

    model, weights = load(params.checkpoint)
    if deadline is not None and encode_estimate(instance, params) > 0.5 * (deadline - time.perf_counter()):
        return None, {"rollouts": 0, "stopped": "time_limit", "skipped": "encoder would outrun the time limit"}
    transforms = list(range(params.augment))
    enc, pre = encode_many(model, instance, transforms, deployed=deployed)
    A = len(transforms)
    which = [np.arange(A)]
    first = [np.full(A, -1)]
    sample = [np.zeros(A, bool)]
    if params.starts > 1:
        starts = _first_moves(enc, pre, weights, params.starts)
        which.append(np.repeat(np.arange(A), params.starts - 1))
        first.append(starts[:, 1:].reshape(-1))
        sample.append(np.zeros(A * (params.starts - 1), bool))
    best, best_value, rollouts = None, -np.inf, 0
    rng = np.random.default_rng(seed)
    groups = [(np.concatenate(which), np.concatenate(sample), np.concatenate(first))]
    if params.samples:
        per = np.repeat(np.arange(A), params.samples)
        for chunk in np.array_split(per, max(1, len(per) // 64)):  # deadline checked between chunks
            groups.append((chunk, np.ones(len(chunk), bool), np.full(len(chunk), -1)))
    late = False
    for gi, (w_idx, s, f) in enumerate(groups):
        if gi > 0 and deadline is not None and time.perf_counter() >= deadline:
            late = True
            break
        decoded = decode(enc, pre, weights, which=w_idx, sample=s, first=f, rng=rng, deadline=deadline)
        cut = deadline is not None and time.perf_counter() >= deadline
        late |= cut
        for routes in decoded:
            if cut:  # maybe unfinished: a robot that has not earned its activation yet goes home
                routes = [r if r and route_value(instance, i, r) > 0.0 else [] for i, r in enumerate(routes)]
            rollouts += 1
            v = objective(instance, routes)
            if v > best_value + 1e-9:
                best, best_value = routes, v
    info: dict[str, Any] = {"rollouts": rollouts, "policy_objective": float(best_value)}
    if late:
        info["stopped"] = "time_limit"
    return best, info


def _first_moves(enc, pre, weights, count: int) -> np.ndarray:
    """``[A, count]`` the most likely distinct first moves per isometry (greedy step 0 logits)."""
    from learned.nco.infer import first_logits

    logits = first_logits(enc, pre, weights)  # [A, m*(n+1)]
    order = np.argsort(-logits, axis=-1, kind="stable")[:, :count]
    legal = np.isfinite(np.take_along_axis(logits, order, -1))
    return np.where(legal, order, -1)


class NcoSolver(PolicySolver):
    """``plan`` on the kit's solver adapter (:class:`learned.kit.solver.PolicySolver`: the
    policy loaded and warmed in ``supports``, the fallback plan, the time limit, the polish)."""

    name: ClassVar[str] = "nco"
    description: ClassVar[str] = (
        "neural construction policy: attention encoder, robot x task pointer decoder, POMO-trained (learned/nco)"
    )
    params_type: ClassVar[type] = NcoParams
    deterministic: ClassVar[bool] = True
    default_checkpoint: ClassVar[Path] = CHECKPOINT
    train_config: ClassVar[str | None] = "nco"
    ships_checkpoint: ClassVar[bool] = True
    #: the empty plan competes (a rollout's plan never scores below it)
    empty_first: ClassVar[bool] = True

    def load(self, path: Path, params: NcoParams):
        return load(str(path))

    def check(self, instance: Instance, policy, params: NcoParams) -> str | None:
        from learned.nco.features import supports

        return supports(instance)

    def estimate(self, instance: Instance, params: NcoParams) -> float:
        return encode_estimate(instance, params)

    def describe(self, policy, params: NcoParams) -> dict[str, Any]:
        return {"augment": params.augment, "starts": params.starts, "samples": params.samples}

    def plan(self, instance: Instance, policy, params: NcoParams, seed: int, deadline: float):
        return plan(instance, params, seed, deadline=deadline)


class NcoLSSolver(NcoSolver):
    name: ClassVar[str] = "nco+ls"
    description: ClassVar[str] = "nco policy, then the toolkit's local search polish"
    #: the polish stops at a local optimum or at the time limit
    deterministic: ClassVar[bool] = False
    polishes: ClassVar[bool] = True


class NcoPolicy:
    """Simulator policy ``nco``: every round the residual instance (allocable robots at their
    positions with what they have left, unheld released tasks) is encoded afresh, with the
    deployed flag of each robot, and decoded; every robot gets its whole planned route."""

    name = "nco"

    def __init__(self, params: NcoParams):
        self.params = params
        load(params.checkpoint)  # load and warm up now, so no round pays for it
        self.reset(0)

    def reset(self, seed: int) -> None:
        self.seed = int(seed)

    def allocate(self, snapshot):
        from mrta_opt.dynamic.residual import allocation_from_routes, residual_instance

        inst = residual_instance(snapshot)
        if inst.n == 0 or inst.m == 0:
            return {}
        deployed = np.array([bool(r.deployed) for r in snapshot.robots], dtype=float)
        routes, _ = plan(inst, self.params, self.seed + snapshot.round, deployed=deployed)
        return allocation_from_routes(inst, routes)


def dynamic_policy(*, time_limit: float = 1.0, params: Any = None):
    """Factory of the simulator's policy registry (entry point ``nco``); the policy needs no
    time budget (one encoding and one decode per round), ``time_limit`` is accepted for the
    contract."""
    return NcoPolicy(make_params(NcoParams, params))


dynamic_policy.requires, dynamic_policy.requires_hint = REQUIRES, LEARNED_EXTRA  # type: ignore[attr-defined]
