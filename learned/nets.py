"""The old path of :mod:`learned.kit.nets` (moved in issue 22): a re-export."""

from learned.kit.nets import *  # noqa: F403
