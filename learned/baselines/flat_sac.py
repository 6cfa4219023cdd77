"""The old path of :mod:`learned.sac_flat.sac` (moved in issue 22): a re-export."""

from learned.sac_flat.sac import *  # noqa: F403
