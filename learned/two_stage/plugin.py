"""The two-stage RL baseline (paper §5.3 (5)) as an ``mrta_opt`` solver and simulator policy
(entry point ``two-stage`` in ``mrta_opt.solvers`` and ``mrta_opt.policies``): the three-layer
solver on a two-stage checkpoint (:mod:`learned.two_stage`).

The default checkpoints are ``learned/checkpoints/two-stage.pt`` and ``two-stage-dynamic.pt``
(made by ``mrta train --config learned/configs/NAME.toml -o runs/NAME``, then copied there;
the committed ones are time-boxed, short runs: their sidecar ``.json`` says how short);
``params.checkpoint`` names any other. Without one, the solver refuses every instance with the
command that makes it (so ``--solvers all`` skips it), and the policy factory says the same in
one line.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

from learned.kit.config import config_hint
from learned.kit.solver import cached_loader, simulator_policy
from learned.three_layer.plugin import CHECKPOINTS, ThreeLayerSolver

#: What makes a three-layer checkpoint a two-stage one (learned/configs/two_stage/two-stage*.toml):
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
    return (
        f"{path} is not a two-stage checkpoint (its config has {', '.join(wrong)}; a two-stage one has "
        f"{', '.join(f'{k} = {v!r}' for k, v in TWO_STAGE.items())}: train it with `mrta train --config "
        f"{config_hint(config)}`)"
    )


_not_two_stage = cached_loader(_check_two_stage)


class TwoStageSolver(ThreeLayerSolver):
    """The two-stage RL baseline (paper §5.3 (5)): the three-layer machinery trained with
    ``learned/configs/two_stage/two-stage.toml`` (positions in the Global layer's attributes, a
    distance-aware sequential Individual Selection, no Sequence layer: routes in pick order,
    because the checkpoint's config says ``sequencer = "none"`` and ``params.sequencer =
    "auto"`` follows it). See :mod:`learned.two_stage`."""

    name: ClassVar[str] = "two-stage"
    description: ClassVar[str] = (
        "two-stage RL baseline (paper §5.3 (5)): attention matching on attributes + "
        "positions, sequential distance-aware selection, no sequence layer"
    )
    default_checkpoint: ClassVar[Path] = CHECKPOINTS / "two-stage.pt"
    train_config: ClassVar[str | None] = "two-stage"
    ships_checkpoint: ClassVar[bool] = False

    def refuse(self, path: Path) -> str | None:  # a three-layer checkpoint ran silently as "two-stage"
        return not_two_stage(path, self.train_config or "two-stage")


#: Simulator policy ``two-stage``: from ``learned/checkpoints/two-stage-dynamic.pt`` unless
#: ``params.checkpoint`` names another (learned/configs/two_stage/two-stage-dynamic.toml makes it).
two_stage_policy = simulator_policy(TwoStageSolver, lambda: CHECKPOINTS / "two-stage-dynamic.pt", "two-stage-dynamic")
