"""The old path of :mod:`learned.three_layer.plugin` (moved in issue 22): a re-export."""

from learned.three_layer.plugin import *  # noqa: F403
