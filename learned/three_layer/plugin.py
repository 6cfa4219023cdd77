"""The learned policy as ``mrta_opt`` solvers (entry points ``three-layer`` and
``three-layer+ls``): one static instance = one allocation round through the three layers, on
the kit's adapter (:mod:`learned.kit.solver`).

The default checkpoint is ``learned/checkpoints/paper-static.pt`` (made by ``mrta train
--config learned/configs/three_layer/paper-static.toml``); ``params.checkpoint`` picks another one.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from mrta_opt.errors import InputError
from mrta_opt.instance import Instance
from mrta_opt.solvers.registry import missing_requirement
from learned.kit.solver import (  # noqa: F401 (old paths)
    LEARNED_EXTRA,
    REQUIRES,
    PolicySolver,
    cached_loader,
    simulator_policy,
)

CHECKPOINTS = Path(__file__).resolve().parents[1] / "checkpoints"  # learned/checkpoints
DEFAULT_CHECKPOINT = CHECKPOINTS / "paper-static.pt"


def _require_torch(field: str) -> None:
    if missing_requirement(ThreeLayerSolver) is not None:
        raise InputError(field, LEARNED_EXTRA)


#: Upper bound of params.n_samples (n_samples = 10^6 ran 56 s on a 1 s limit).
MAX_SAMPLES = 10_000


@dataclass(frozen=True)
class ThreeLayerParams:
    #: "greedy" (the Global layer's ``decode``, then argmax selection) or "sample" (best of
    #: n_samples drawn in both layers + the greedy plan, by eq. 4).
    mode: str = "greedy"
    #: Samples drawn with mode "sample" (best of them and the greedy plan is kept).
    n_samples: int = 16
    #: Checkpoint path; empty = the solver's packaged checkpoint (three-layer:
    #: paper-static.pt; two-stage: two-stage.pt; three-layer-distance: paper-static-distance.pt).
    checkpoint: str = ""
    #: Sequence layer: "auto" (the checkpoint config's ``sequencer``; where that is "auto" too,
    #: the pointer network if its checkpoint exists, else insertion), "pointer", "insertion",
    #: "none" (no Sequence layer: pick order).
    sequencer: str = "auto"
    #: Global layer decode: "auto" (the checkpoint config's ``global_decode``; checkpoints from
    #: before the field: "pack"), "argmax" (the paper: argmax of π per task; with mode
    #: "sample", best-of-N draws from π), "sample" (greedy draws one k ~ π per task, seeded),
    #: "pack" (a variant: capacity-aware packing of π; sampled packing with mode "sample").
    decode: str = "auto"

    def __post_init__(self) -> None:
        if self.mode not in ("greedy", "sample"):
            raise InputError("params.mode", f"expected 'greedy' or 'sample', got {self.mode!r}")
        if (
            isinstance(self.n_samples, bool)
            or not isinstance(self.n_samples, int)
            or not 1 <= self.n_samples <= MAX_SAMPLES
        ):
            raise InputError("params.n_samples", f"expected an integer in [1, {MAX_SAMPLES}], got {self.n_samples!r}")
        if self.sequencer not in ("auto", "pointer", "insertion", "none"):
            raise InputError("params.sequencer", f"expected auto, pointer, insertion or none, got {self.sequencer!r}")
        if self.decode not in ("auto", "argmax", "sample", "pack"):
            raise InputError("params.decode", f"expected auto, argmax, sample or pack, got {self.decode!r}")


def load_policy(path: str | Path = DEFAULT_CHECKPOINT, *, sequencer: str = "auto", decode: str = "auto"):
    """A :class:`~learned.three_layer.policy.ThreeLayerPolicy` from a checkpoint (cached per file version)."""
    _require_torch("three-layer")
    p = Path(path) if str(path) else DEFAULT_CHECKPOINT
    if not p.is_file():
        raise InputError(
            "checkpoint",
            f"{p} not found; train one with `mrta train --config "
            f"learned/configs/three_layer/paper-static.toml --out runs/NAME` and copy its "
            f"checkpoint.pt there (or pass params.checkpoint)",
        )
    return _load(p, sequencer, decode)


def _build(path: str, sequencer: str, decode: str = "auto"):
    from learned.three_layer import checkpoint
    from learned.three_layer.policy import ThreeLayerPolicy
    from learned.three_layer.sequencing import default_sequencer

    from mrta_opt.generate import generate

    cfg, nets, _ = checkpoint.load(path)
    policy = ThreeLayerPolicy(
        nets["actor"],
        nets["selector"],
        k=cfg.k,
        use_position=cfg.use_position,
        allow_stop=cfg.allow_stop,
        sequencer=default_sequencer(cfg.sequencer if sequencer == "auto" else sequencer),
        selection_distance=cfg.selection_distance,
        global_decode=cfg.global_decode if decode == "auto" else decode,
        dynamic_scale=cfg.dynamic_scale,
        global_layer=cfg.global_layer,
    )
    # Warm-up: torch's first forward through each module costs ~0.5 s (lazy kernel set-up);
    # pay it here, with the load, so the first solve is timed like every later one.
    policy.plan(generate("uniform", n=8, m=3, k=cfg.k, seed=0))
    return policy


_load = cached_loader(_build)

#: Seconds per task² of the policy's first candidate (selection over robots × tasks; 2.6 s at
#: n = 2 000, m = 40 on the shared 2-core box under load, ~45 s at n = 10 000): above half the
#: time left, the solvers do not start it and return the cheap first plan instead.
SELECT_S_PER_TASK2 = 6.5e-7


def select_estimate(instance: Instance) -> float:
    """Seconds the policy's first candidate is expected to take (:data:`SELECT_S_PER_TASK2` × n²)."""
    return SELECT_S_PER_TASK2 * float(instance.n) ** 2


class ThreeLayerSolver(PolicySolver):
    """The three layers on one static instance (:class:`learned.kit.solver.PolicySolver`)."""

    name: ClassVar[str] = "three-layer"
    description: ClassVar[str] = "paper's three-layer RL policy (global allocation, selection, sequence)"
    params_type: ClassVar[type[ThreeLayerParams]] = ThreeLayerParams
    #: checkpoint used when params.checkpoint is empty (shipped with the package)
    default_checkpoint: ClassVar[Path] = DEFAULT_CHECKPOINT
    train_config: ClassVar[str | None] = "paper-static"
    ships_checkpoint: ClassVar[bool] = True

    def load(self, path: Path, params: ThreeLayerParams):
        return load_policy(path, sequencer=params.sequencer, decode=params.decode)

    def estimate(self, instance: Instance, params: ThreeLayerParams) -> float:
        return select_estimate(instance)

    def describe(self, policy, params: ThreeLayerParams) -> dict[str, Any]:
        return {"mode": params.mode, "sequencer": type(policy.sequencer).__name__, "decode": policy.global_decode}

    def plan(self, instance: Instance, policy, params: ThreeLayerParams, seed: int, deadline: float):
        plan = policy.plan(instance, mode=params.mode, n_samples=params.n_samples, seed=seed, deadline=deadline)
        return plan.routes, {"policy_objective": plan.value}


class ThreeLayerLSSolver(ThreeLayerSolver):
    name: ClassVar[str] = "three-layer+ls"
    description: ClassVar[str] = "three-layer RL policy, then the toolkit's local search polish"
    #: the polish stops at a local optimum or at the time limit: runs repeat exactly only when
    #: the local optimum comes first (the contract test gives it a non-binding limit)
    deterministic: ClassVar[bool] = False
    polishes: ClassVar[bool] = True


DYNAMIC_CHECKPOINT = CHECKPOINTS / "paper-dynamic.pt"
#: Factory for the simulator's policy registry (entry point ``three-layer`` in the
#: ``mrta_opt.policies`` group): the three layers on each allocation round, from the
#: ``paper-dynamic`` checkpoint unless ``params.checkpoint`` names another.
dynamic_policy = simulator_policy(ThreeLayerSolver, lambda: DYNAMIC_CHECKPOINT, "paper-dynamic")


# ---------------------------------------------------------------- the distance-aware variant
DISTANCE_CHECKPOINT = CHECKPOINTS / "paper-static-distance.pt"
DYNAMIC_DISTANCE_CHECKPOINT = CHECKPOINTS / "paper-dynamic-distance.pt"


class ThreeLayerDistanceSolver(ThreeLayerSolver):
    """The same three layers trained with learned/configs/three_layer/paper-static-distance.toml: the
    Global layer also sees positions and is rewarded with eq. 4, and Individual Selection
    sees and pays each leg (learned.three_layer.individual_selection). Not the paper's setting, so it is
    reported under its own name next to ``three-layer``."""

    name: ClassVar[str] = "three-layer-distance"
    description: ClassVar[str] = (
        "three-layer RL policy, variant: positions in the global layer, "
        "distance-aware selection (not the paper's setting)"
    )
    default_checkpoint: ClassVar[Path] = DISTANCE_CHECKPOINT
    train_config: ClassVar[str | None] = "paper-static-distance"


#: Simulator policy ``three-layer-distance``: :data:`dynamic_policy` with the
#: ``paper-dynamic-distance`` checkpoint (learned/configs/three_layer/paper-dynamic-distance.toml).
dynamic_distance_policy = simulator_policy(
    ThreeLayerDistanceSolver, lambda: DYNAMIC_DISTANCE_CHECKPOINT, "paper-dynamic-distance"
)
