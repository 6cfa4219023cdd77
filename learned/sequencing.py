"""The old path of :mod:`learned.three_layer.sequencing` (moved in issue 22): a re-export."""

from learned.three_layer.sequencing import *  # noqa: F403
