"""The old path of :mod:`learned.three_layer.sac` (moved in issue 22): a re-export."""

from learned.three_layer.sac import *  # noqa: F403
