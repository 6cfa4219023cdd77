"""The old path of :mod:`learned.three_layer.individual_selection` (moved in issue 22): a re-export."""

from learned.three_layer.individual_selection import *  # noqa: F403
