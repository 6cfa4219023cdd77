"""The old path of :mod:`learned.three_layer.checkpoint` (moved in issue 22): a re-export."""

from learned.three_layer.checkpoint import *  # noqa: F403
