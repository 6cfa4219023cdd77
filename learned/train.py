"""The old path of :mod:`learned.three_layer.train` (moved in issue 22): a re-export."""

from learned.three_layer.train import *  # noqa: F403
