"""The old path of :mod:`learned.three_layer.policy` (moved in issue 22): a re-export."""

from learned.three_layer.policy import *  # noqa: F403
