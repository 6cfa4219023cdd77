"""The old path of :mod:`learned.three_layer.features` (moved in issue 22): a re-export."""

from learned.three_layer.features import *  # noqa: F403
