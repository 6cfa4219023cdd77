"""A time limit counted from a start: the one deadline a solver asks."""

from __future__ import annotations

import time

from mrta_opt import fields
from mrta_opt.budget.overrun import Headroom, Overrun


class MaxRuntime:
    """``time_limit`` seconds from ``start`` (a ``time.perf_counter()`` value; now when None).

    ``deadline`` is ``start + time_limit``; ``expired()`` is True from the deadline on. A
    share of the limit is ``at(share)`` (an absolute time counted from the start) or
    ``child(share)`` (a budget counted from now, never past this one's deadline).

    ``time_limit`` must lie in (0, 86 400] s (:func:`mrta_opt.fields.time_limit`;
    :class:`~mrta_opt.errors.InputError` naming ``where`` otherwise); ``empty_ok`` also takes 0."""

    __slots__ = ("time_limit", "start", "deadline")

    def __init__(
        self, time_limit: float, *, start: float | None = None, where: str = "time_limit", empty_ok: bool = False
    ):
        if empty_ok and fields.number(time_limit, where, nonneg=True) == 0:
            self.time_limit = 0.0  # a budget of nothing: expired from the start
        else:
            self.time_limit = fields.time_limit(time_limit, where)
        self.start = time.perf_counter() if start is None else float(start)
        self.deadline = self.start + self.time_limit

    @classmethod
    def _span(cls, start: float, seconds: float) -> MaxRuntime:
        """A derived budget (a share, a headroom): not validated, ``seconds`` may be <= 0."""
        out = cls.__new__(cls)
        out.time_limit, out.start, out.deadline = seconds, start, start + seconds
        return out

    def __call__(self, value: float | None = None) -> bool:
        """The stopping-criterion form of :meth:`expired`."""
        return self.expired()

    def __repr__(self) -> str:
        return f"MaxRuntime({self.time_limit!r}, start={self.start!r})"

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def remaining(self) -> float:
        """Seconds left to the deadline, 0 once it passed."""
        return max(0.0, self.deadline - time.perf_counter())

    def expired(self) -> bool:
        return time.perf_counter() >= self.deadline

    def share(self, fraction: float) -> float:
        """``fraction`` of the time limit, in seconds."""
        return fraction * self.time_limit

    def at(self, fraction: float) -> float:
        """The time (``perf_counter``) when ``fraction`` of the limit has passed since the start."""
        return self.start + fraction * self.time_limit

    def child(self, fraction: float) -> MaxRuntime:
        """A budget of ``fraction`` of the limit counted from now, cut at this deadline."""
        now = time.perf_counter()
        return MaxRuntime._span(now, min(fraction * self.time_limit, self.deadline - now))

    def rest(self, fraction: float) -> MaxRuntime:
        """This budget cut to ``fraction`` of what is left from now (same start)."""
        elapsed = time.perf_counter() - self.start
        return MaxRuntime._span(self.start, min(self.time_limit, elapsed + fraction * (self.time_limit - elapsed)))

    def kept_back(self, rule: Headroom) -> MaxRuntime:
        """This budget less the headroom ``rule`` keeps back (same start, earlier deadline)."""
        return MaxRuntime._span(self.start, rule.usable(self.time_limit))

    def hard_stop(self, rule: Overrun) -> MaxRuntime:
        """The budget past whose deadline ``rule`` stops or abandons the run (same start)."""
        return MaxRuntime._span(self.start, rule.allowed(self.time_limit))
