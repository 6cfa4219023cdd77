"""The learned baselines as ``mrta_opt`` solvers and simulator policies (entry points
``sac-flat`` and ``two-stage`` in ``mrta_opt.solvers`` and ``mrta_opt.policies``).

The default checkpoints are ``learned/checkpoints/sac-flat.pt``, ``sac-flat-dynamic.pt``,
``two-stage.pt`` and ``two-stage-dynamic.pt`` (made by ``mrta train --config
learned/configs/NAME.toml -o runs/NAME``, then copied there; the committed ones are
time-boxed, short runs: their sidecar ``.json`` says how short); ``params.checkpoint`` names
any other. Without one, the solver refuses every instance with the command that makes it (so
``--solvers all`` skips it), and the policy factory says the same in one line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from mrta_opt.errors import InputError
from mrta_opt.instance import Instance
from mrta_opt.solvers.registry import missing_requirement
from learned.kit.solver import (LEARNED_EXTRA, PolicySolver, cached_loader, missing_checkpoint,  # noqa: F401
                                simulator_policy)
from learned.three_layer.plugin import CHECKPOINTS, ThreeLayerSolver

SEQUENCER_CHOICES = ("auto", "pointer", "insertion", "none")


# ------------------------------------------------------------------------------ sac-flat
@dataclass(frozen=True)
class SacFlatParams:
    #: Checkpoint path; empty = learned/checkpoints/sac-flat.pt (sac-flat-dynamic.pt for the policy).
    checkpoint: str = ""
    #: Sequence layer: "auto" (the one the checkpoint's config names: insertion in the
    #: committed configs), "insertion", "pointer" (the trained §4.3 layer) or "none" (repair order).
    sequencer: str = "auto"

    def __post_init__(self) -> None:
        if self.sequencer not in SEQUENCER_CHOICES:
            raise InputError("params.sequencer", f"expected one of {', '.join(SEQUENCER_CHOICES)}, "
                                                 f"got {self.sequencer!r}")


def load_flat(path: str | Path, sequencer: str = "auto"):
    """A :class:`~learned.baselines.flat_sac.FlatPolicy` from a checkpoint (cached per file version)."""
    if missing_requirement(SacFlatSolver) is not None:
        raise InputError("sac-flat", LEARNED_EXTRA)
    p = Path(path)
    if not p.is_file():
        raise InputError("params.checkpoint", f"{p} not found")
    return _load_flat(p, sequencer)


def _build_flat(path: str, sequencer: str):
    from learned.baselines.flat_sac import FlatPolicy, load
    from learned.three_layer.sequencing import default_sequencer

    cfg, nets, _ = load(path)
    return FlatPolicy(nets["actor"], cfg, default_sequencer(cfg.sequencer if sequencer == "auto" else sequencer))


_load_flat = cached_loader(_build_flat)


class SacFlatSolver(PolicySolver):
    name: ClassVar[str] = "sac-flat"
    description: ClassVar[str] = ("flat discrete SAC baseline (paper §5.3 (3)): one state vector, M + 1 "
                                  "actions per task, argmax at inference")
    params_type: ClassVar[type[SacFlatParams]] = SacFlatParams
    deterministic: ClassVar[bool] = True  # argmax decode, deterministic sequencers
    default_checkpoint: ClassVar[Path] = CHECKPOINTS / "sac-flat.pt"
    train_config: ClassVar[str | None] = "sac-flat"

    def load(self, path: Path, params: SacFlatParams):
        return load_flat(path, params.sequencer)

    def check(self, instance: Instance, policy, params: SacFlatParams) -> str | None:
        from learned.baselines.flat_sac import too_large

        return super().check(instance, policy, params) or too_large(policy.cfg, instance.n, instance.m)

    def describe(self, policy, params: SacFlatParams) -> dict[str, Any]:
        return {"sequencer": type(policy.sequencer).__name__}

    def plan(self, instance: Instance, policy, params: SacFlatParams, seed: int, deadline: float):
        return policy.plan(instance), {}


#: Simulator policy ``sac-flat``: the flat actor on every round, from
#: ``learned/checkpoints/sac-flat-dynamic.pt`` unless ``params.checkpoint`` names another.
sac_flat_policy = simulator_policy(SacFlatSolver, lambda: CHECKPOINTS / "sac-flat-dynamic.pt", "sac-flat-dynamic")


# ----------------------------------------------------------------------------- two-stage
#: What makes a three-layer checkpoint a two-stage one (learned/configs/two-stage*.toml):
#: positions in the Global layer, the distance-aware sequential selection, no Sequence layer.
TWO_STAGE = {"use_position": True, "selection_distance": True, "sequencer": "none", "global_layer": True}


def not_two_stage(path: str | Path, config: str = "two-stage") -> str | None:
    """Why the checkpoint at ``path`` is not a two-stage one (its recorded config), else None
    (``config``: the training config the message names)."""
    p = Path(path)
    return _not_two_stage(p, config) if p.is_file() else None


def _check_two_stage(path: str, config: str) -> str | None:
    from learned.three_layer.checkpoint import read

    cfg = {"global_layer": True, **read(path)["config"]}  # (checkpoints from before global_layer: True)
    wrong = [f"{k} = {cfg.get(k)!r}" for k, v in TWO_STAGE.items() if cfg.get(k) != v]
    if not wrong:
        return None
    return (f"{path} is not a two-stage checkpoint (its config has {', '.join(wrong)}; a two-stage one has "
            f"{', '.join(f'{k} = {v!r}' for k, v in TWO_STAGE.items())}: train it with `mrta train --config "
            f"learned/configs/{config}.toml`)")


_not_two_stage = cached_loader(_check_two_stage)


class TwoStageSolver(ThreeLayerSolver):
    """The two-stage RL baseline (paper §5.3 (5)): the three-layer machinery trained with
    ``learned/configs/two-stage.toml`` (positions in the Global layer's attributes, a
    distance-aware sequential Individual Selection, no Sequence layer: routes in pick order,
    because the checkpoint's config says ``sequencer = "none"`` and ``params.sequencer =
    "auto"`` follows it). See :mod:`learned.baselines`."""

    name: ClassVar[str] = "two-stage"
    description: ClassVar[str] = ("two-stage RL baseline (paper §5.3 (5)): attention matching on attributes + "
                                  "positions, sequential distance-aware selection, no sequence layer")
    default_checkpoint: ClassVar[Path] = CHECKPOINTS / "two-stage.pt"
    train_config: ClassVar[str | None] = "two-stage"
    ships_checkpoint: ClassVar[bool] = False

    def refuse(self, path: Path) -> str | None:  # a three-layer checkpoint ran silently as "two-stage"
        return not_two_stage(path, self.train_config or "two-stage")


#: Simulator policy ``two-stage``: from ``learned/checkpoints/two-stage-dynamic.pt`` unless
#: ``params.checkpoint`` names another (learned/configs/two-stage-dynamic.toml makes it).
two_stage_policy = simulator_policy(TwoStageSolver, lambda: CHECKPOINTS / "two-stage-dynamic.pt", "two-stage-dynamic")
