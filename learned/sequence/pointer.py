"""The old path of :mod:`learned.three_layer.sequence.pointer` (moved in issue 22): a re-export."""

from learned.three_layer.sequence.pointer import *  # noqa: F403
