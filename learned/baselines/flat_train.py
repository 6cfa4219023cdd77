"""The old path of :mod:`learned.sac_flat.train` (moved in issue 22): a re-export."""

from learned.sac_flat.train import *  # noqa: F403
