"""The old path of :mod:`learned.three_layer.selection_only` (moved in issue 22): a re-export."""

from learned.three_layer.selection_only import *  # noqa: F403
