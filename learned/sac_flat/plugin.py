"""The flat discrete SAC baseline as an ``mrta_opt`` solver and simulator policy (entry point
``sac-flat`` in ``mrta_opt.solvers`` and ``mrta_opt.policies``), on the kit's adapter
(:mod:`learned.kit.solver`).

The default checkpoints are ``learned/checkpoints/sac-flat.pt`` and ``sac-flat-dynamic.pt``
(made by ``mrta train --config learned/configs/NAME.toml -o runs/NAME``, then copied there;
the committed ones are time-boxed, short runs: their sidecar ``.json`` says how short);
``params.checkpoint`` names any other. Without one, the solver refuses every instance with the
command that makes it (so ``--solvers all`` skips it), and the policy factory says the same in
one line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from mrta_opt.errors import InputError
from mrta_opt.instance import Instance
from mrta_opt.solvers.registry import missing_requirement
from learned.kit.solver import (
    LEARNED_EXTRA,
    PolicySolver,
    cached_loader,
    missing_checkpoint,  # noqa: F401
    simulator_policy,
)
from learned.three_layer.plugin import CHECKPOINTS

SEQUENCER_CHOICES = ("auto", "pointer", "insertion", "none")


@dataclass(frozen=True)
class SacFlatParams:
    #: Checkpoint path; empty = learned/checkpoints/sac-flat.pt (sac-flat-dynamic.pt for the policy).
    checkpoint: str = ""
    #: Sequence layer: "auto" (the one the checkpoint's config names: insertion in the
    #: committed configs), "insertion", "pointer" (the trained §4.3 layer) or "none" (repair order).
    sequencer: str = "auto"

    def __post_init__(self) -> None:
        if self.sequencer not in SEQUENCER_CHOICES:
            raise InputError(
                "params.sequencer", f"expected one of {', '.join(SEQUENCER_CHOICES)}, got {self.sequencer!r}"
            )


def load_flat(path: str | Path, sequencer: str = "auto"):
    """A :class:`~learned.sac_flat.sac.FlatPolicy` from a checkpoint (cached per file version)."""
    if missing_requirement(SacFlatSolver) is not None:
        raise InputError("sac-flat", LEARNED_EXTRA)
    p = Path(path)
    if not p.is_file():
        raise InputError("params.checkpoint", f"{p} not found")
    return _load_flat(p, sequencer)


def _build_flat(path: str, sequencer: str):
    from learned.sac_flat.sac import FlatPolicy, load
    from learned.three_layer.sequencing import default_sequencer

    cfg, nets, _ = load(path)
    return FlatPolicy(nets["actor"], cfg, default_sequencer(cfg.sequencer if sequencer == "auto" else sequencer))


_load_flat = cached_loader(_build_flat)


class SacFlatSolver(PolicySolver):
    name: ClassVar[str] = "sac-flat"
    description: ClassVar[str] = (
        "flat discrete SAC baseline (paper §5.3 (3)): one state vector, M + 1 actions per task, argmax at inference"
    )
    params_type: ClassVar[type[SacFlatParams]] = SacFlatParams
    deterministic: ClassVar[bool] = True  # argmax decode, deterministic sequencers
    default_checkpoint: ClassVar[Path] = CHECKPOINTS / "sac-flat.pt"
    train_config: ClassVar[str | None] = "sac-flat"

    def load(self, path: Path, params: SacFlatParams):
        return load_flat(path, params.sequencer)

    def check(self, instance: Instance, policy, params: SacFlatParams) -> str | None:
        from learned.sac_flat.sac import too_large

        return super().check(instance, policy, params) or too_large(policy.cfg, instance.n, instance.m)

    def describe(self, policy, params: SacFlatParams) -> dict[str, Any]:
        return {"sequencer": type(policy.sequencer).__name__}

    def plan(self, instance: Instance, policy, params: SacFlatParams, seed: int, deadline: float):
        return policy.plan(instance), {}


#: Simulator policy ``sac-flat``: the flat actor on every round, from
#: ``learned/checkpoints/sac-flat-dynamic.pt`` unless ``params.checkpoint`` names another.
sac_flat_policy = simulator_policy(SacFlatSolver, lambda: CHECKPOINTS / "sac-flat-dynamic.pt", "sac-flat-dynamic")
