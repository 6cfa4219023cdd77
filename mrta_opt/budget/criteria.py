"""Several stopping criteria at once."""

from __future__ import annotations

from typing import Callable, Sequence

from mrta_opt.errors import InputError

Criterion = Callable[[float | None], bool]


class MultipleCriteria:
    """Stops when any criterion does. Every criterion sees every call (an iteration counter
    counts even when the clock already says stop), so their counts stay comparable."""

    __slots__ = ("criteria",)

    def __init__(self, criteria: Sequence[Criterion]):
        if not criteria:
            raise InputError("criteria", "expected one or more stopping criteria")
        self.criteria = tuple(criteria)

    def __call__(self, value: float | None = None) -> bool:
        return any([c(value) for c in self.criteria])

    def __repr__(self) -> str:
        return f"MultipleCriteria({list(self.criteria)!r})"
