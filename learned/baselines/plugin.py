"""The old path of :mod:`learned.sac_flat.plugin` and :mod:`learned.two_stage.plugin` (split in
issue 22): a re-export of both (the old entry points ``learned.baselines.plugin:SacFlatSolver``,
``:TwoStageSolver``, ``:sac_flat_policy`` and ``:two_stage_policy`` load from here)."""

from learned.sac_flat.plugin import *  # noqa: F403
from learned.two_stage.plugin import *  # noqa: F403
