"""An iteration budget: generations, rounds, solutions."""

from __future__ import annotations

from mrta_opt import fields


class MaxIterations:
    """Stops after ``max_iterations`` calls: the first ``max_iterations`` calls say go on.
    ``done`` counts the calls that did (the iterations run)."""

    __slots__ = ("max_iterations", "calls")

    def __init__(self, max_iterations: int, *, where: str = "max_iterations"):
        self.max_iterations = fields.integer(max_iterations, where, low=0)
        self.calls = 0

    def __call__(self, value: float | None = None) -> bool:
        self.calls += 1
        return self.calls > self.max_iterations

    @property
    def done(self) -> int:
        return min(self.calls, self.max_iterations)

    def __repr__(self) -> str:
        return f"MaxIterations({self.max_iterations})"
