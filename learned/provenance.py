"""The old path of :mod:`learned.kit.provenance` (moved in issue 22): a re-export."""

from learned.kit.provenance import *  # noqa: F403
