"""Stop once the best value has not improved for so many calls."""

from __future__ import annotations

from mrta_opt import fields


class NoImprovement:
    """Stops when ``max_iterations`` calls in a row brought no value below the best (lower is
    better, as in PyVRP's costs)."""

    __slots__ = ("max_iterations", "best", "stale")

    def __init__(self, max_iterations: int, *, where: str = "no_improvement"):
        self.max_iterations = fields.integer(max_iterations, where, low=1)
        self.best: float | None = None
        self.stale = 0

    def __call__(self, value: float | None = None) -> bool:
        if value is not None and (self.best is None or value < self.best):
            self.best, self.stale = value, 0
        else:
            self.stale += 1
        return self.stale >= self.max_iterations

    def __repr__(self) -> str:
        return f"NoImprovement({self.max_iterations})"
