"""The old path of :mod:`learned.kit.runfolder` (the run folder every trainer writes); kept
for the code that imports it from here (the nco trainer)."""

from learned.kit.runfolder import *  # noqa: F401,F403
from learned.kit.runfolder import __all__  # noqa: F401
