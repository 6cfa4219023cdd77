"""The old path of :mod:`learned.three_layer.config` (moved in issue 22): a re-export."""

from learned.three_layer.config import *  # noqa: F403
