"""The old path of :mod:`learned.three_layer.global_allocation` (moved in issue 22): a re-export."""

from learned.three_layer.global_allocation import *  # noqa: F403
