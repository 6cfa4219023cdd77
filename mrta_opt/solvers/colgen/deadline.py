"""The column generation's wall-clock stop: long steps (completion DP, ng tables, pricing of a
class, seeding columns) call :func:`check` as they go and raise :class:`Interrupted` past the
deadline; whoever started the step catches it and keeps only results of steps that finished
(an interrupted exact pricing proves nothing, so its round's bound is not used)."""

from __future__ import annotations

import time


class Interrupted(Exception):
    """The deadline passed in the middle of a step; its partial result is discarded."""


def check(deadline: float) -> None:
    if time.perf_counter() > deadline:
        raise Interrupted
