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

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from mrta_opt.errors import InputError
from mrta_opt.evaluator import IndexRoutes
from mrta_opt.instance import Instance
from mrta_opt.solvers.base import SolveResult, Trace, make_params
from mrta_opt.solvers.registry import missing_requirement
from learned.plugin import CHECKPOINTS, LEARNED_EXTRA, REQUIRES, ThreeLayerParams, ThreeLayerSolver, load_policy

SEQUENCER_CHOICES = ("auto", "pointer", "insertion", "none")


def missing_checkpoint(name: str, path: Path, config: str) -> str:
    """The one line that says a default checkpoint is absent and which command makes it."""
    return (f"no trained {name} checkpoint at {path}; make one with `mrta train --config learned/configs/"
            f"{config}.toml -o runs/{config}` and pass params.checkpoint=runs/{config}/checkpoint.pt "
            f"(or copy it to {path})")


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
    return _load_flat(str(p.resolve()), p.stat().st_mtime_ns, sequencer)


@functools.lru_cache(maxsize=8)
def _load_flat(path: str, mtime: int, sequencer: str):
    from learned.baselines.flat_sac import FlatPolicy, load
    from learned.sequencing import default_sequencer

    cfg, nets, _ = load(path)
    return FlatPolicy(nets["actor"], cfg, default_sequencer(cfg.sequencer if sequencer == "auto" else sequencer))


class SacFlatSolver:
    name: ClassVar[str] = "sac-flat"
    description: ClassVar[str] = ("flat discrete SAC baseline (paper §5.3 (3)): one state vector, M + 1 "
                                  "actions per task, argmax at inference")
    params_type: ClassVar[type[SacFlatParams]] = SacFlatParams
    warm_start: ClassVar[bool] = False
    deterministic: ClassVar[bool] = True  # argmax decode, deterministic sequencers
    default_checkpoint: ClassVar[Path] = CHECKPOINTS / "sac-flat.pt"
    train_config: ClassVar[str] = "sac-flat"
    requires: ClassVar[tuple[str, ...]] = REQUIRES
    requires_hint: ClassVar[str] = LEARNED_EXTRA

    def supports(self, instance: Instance, params: SacFlatParams | None = None) -> str | None:
        missing = missing_requirement(self)
        if missing is not None:
            return missing
        given = params.checkpoint if params is not None else ""
        path = Path(given or self.default_checkpoint)
        if not path.is_file():
            # a path the user named: solve() raises the one-line error naming params.checkpoint
            return None if given else missing_checkpoint(self.name, path, self.train_config)
        from learned.baselines.flat_sac import too_large

        policy = load_flat(path)
        if instance.k != policy.k:
            return f"the checkpoint was trained for K = {policy.k} resources, instance has K = {instance.k}"
        return too_large(policy.cfg, instance.n, instance.m)

    def solve(self, instance: Instance, *, time_limit: float, seed: int,
              params: SacFlatParams | None = None, initial: IndexRoutes | None = None) -> SolveResult:
        p = make_params(SacFlatParams, params)
        policy = load_flat(p.checkpoint or self.default_checkpoint, p.sequencer)
        reason = self.supports(instance, p)
        if reason is not None:
            raise InputError("instance", reason)
        trace = Trace(instance)
        trace.offer(policy.plan(instance))
        result = trace.result()
        return SolveResult(routes=result.routes, trace=result.trace,
                           info={"sequencer": type(policy.sequencer).__name__})


def sac_flat_policy(*, time_limit: float = 1.0, params: Any = None):
    """Simulator policy ``sac-flat``: the flat actor on every round, from
    ``learned/checkpoints/sac-flat-dynamic.pt`` unless ``params.checkpoint`` names another."""
    p = make_params(SacFlatParams, params)
    path = Path(p.checkpoint or CHECKPOINTS / "sac-flat-dynamic.pt")
    if not path.is_file():
        raise InputError("params.checkpoint", f"{path} not found" if p.checkpoint else
                         missing_checkpoint("sac-flat", path, "sac-flat-dynamic"))
    return load_flat(path, p.sequencer)


# ----------------------------------------------------------------------------- two-stage
#: What makes a three-layer checkpoint a two-stage one (learned/configs/two-stage*.toml):
#: positions in the Global layer, the distance-aware sequential selection, no Sequence layer.
TWO_STAGE = {"use_position": True, "selection_distance": True, "sequencer": "none", "global_layer": True}


def not_two_stage(path: str | Path) -> str | None:
    """Why the checkpoint at ``path`` is not a two-stage one (its recorded config), else None."""
    p = Path(path)
    return _not_two_stage(str(p.resolve()), p.stat().st_mtime_ns) if p.is_file() else None


@functools.lru_cache(maxsize=8)
def _not_two_stage(path: str, mtime: int) -> str | None:
    from learned.checkpoint import read

    cfg = {"global_layer": True, **read(path)["config"]}  # (checkpoints from before global_layer: True)
    wrong = [f"{k} = {cfg.get(k)!r}" for k, v in TWO_STAGE.items() if cfg.get(k) != v]
    if not wrong:
        return None
    return (f"{path} is not a two-stage checkpoint (its config has {', '.join(wrong)}; a two-stage one has "
            f"{', '.join(f'{k} = {v!r}' for k, v in TWO_STAGE.items())}: train it with `mrta train --config "
            "learned/configs/two-stage.toml`)")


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
    train_config: ClassVar[str] = "two-stage"

    def supports(self, instance: Instance, params: ThreeLayerParams | None = None) -> str | None:
        given = params.checkpoint if params is not None else ""
        if not given and missing_requirement(self) is None and not self.default_checkpoint.is_file():
            return missing_checkpoint(self.name, self.default_checkpoint, self.train_config)
        reason = super().supports(instance, params)
        if reason is None and not given:  # (a checkpoint the user named: solve() raises naming params.checkpoint)
            reason = not_two_stage(self.default_checkpoint)
        return reason

    def _plan(self, instance: Instance, seed: int, params: ThreeLayerParams, trace, time_limit: float):
        if params.checkpoint and not Path(params.checkpoint).is_file():  # (not the three-layer message)
            raise InputError("params.checkpoint", f"{params.checkpoint} not found; "
                             + missing_checkpoint(self.name, self.default_checkpoint, self.train_config))
        wrong = not_two_stage(params.checkpoint or self.default_checkpoint)
        if wrong is not None:  # a three-layer checkpoint ran silently as "two-stage"
            raise InputError("params.checkpoint", wrong)
        return super()._plan(instance, seed, params, trace, time_limit)


def two_stage_policy(*, time_limit: float = 1.0, params: Any = None):
    """Simulator policy ``two-stage``: from ``learned/checkpoints/two-stage-dynamic.pt`` unless
    ``params.checkpoint`` names another (learned/configs/two-stage-dynamic.toml makes it)."""
    p = make_params(ThreeLayerParams, params)
    path = Path(p.checkpoint or CHECKPOINTS / "two-stage-dynamic.pt")
    if not path.is_file():
        raise InputError("params.checkpoint", f"{path} not found" if p.checkpoint else
                         missing_checkpoint("two-stage", path, "two-stage-dynamic"))
    wrong = not_two_stage(path)
    if wrong is not None:
        raise InputError("params.checkpoint", wrong.replace("two-stage.toml", "two-stage-dynamic.toml"))
    return load_policy(path, sequencer=p.sequencer)


for _factory in (sac_flat_policy, two_stage_policy):  # read by mrta_opt.dynamic.registry
    _factory.requires, _factory.requires_hint = REQUIRES, LEARNED_EXTRA
