"""A deadline that interrupts a long step (the column generation's completion DP, ng tables,
pricing of a class, seeding columns): the step calls :func:`check` as it goes, which raises
:class:`Interrupted` past the deadline; whoever started the step catches it and keeps only
results of steps that finished (an interrupted exact pricing proves nothing, so its round's
bound is not used)."""

from __future__ import annotations

import time


class Interrupted(Exception):
    """The deadline passed in the middle of a step; its partial result is discarded."""


def check(deadline: float) -> None:
    """Raise :class:`Interrupted` once ``time.perf_counter()`` is past ``deadline`` (a budget's
    :attr:`~mrta_opt.budget.MaxRuntime.deadline`)."""
    if time.perf_counter() > deadline:
        raise Interrupted
