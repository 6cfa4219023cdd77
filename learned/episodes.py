"""The old path of :mod:`learned.three_layer.episodes` (moved in issue 22): a re-export."""

from learned.three_layer.episodes import *  # noqa: F403
