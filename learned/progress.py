"""The old path of :mod:`learned.kit.progress` (moved in issue 22): a re-export."""

from learned.kit.progress import *  # noqa: F403
