"""The old path of :mod:`learned.three_layer.sequence.held_karp` (moved in issue 22): a re-export."""

from learned.three_layer.sequence.held_karp import *  # noqa: F403
