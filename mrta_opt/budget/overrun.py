"""The overrun rules, named in one place: how far past its time limit a run may go, and how
much of the limit an engine keeps back for the work after it returns.

A rule is ``factor × limit + slack`` seconds (:class:`Overrun`) or ``limit × (1 - share) -
seconds`` (:class:`Headroom`); :meth:`MaxRuntime.hard_stop <mrta_opt.budget.MaxRuntime.hard_stop>`
and :meth:`MaxRuntime.kept_back <mrta_opt.budget.MaxRuntime.kept_back>` apply them to a budget.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Overrun:
    """A run may take at most ``factor × time_limit + slack`` seconds."""

    factor: float
    slack: float

    def allowed(self, time_limit: float) -> float:
        """The most seconds a run with ``time_limit`` may take."""
        return self.factor * time_limit + self.slack

    def exceeded(self, runtime: float, time_limit: float) -> bool:
        return runtime > self.allowed(time_limit)

    def text(self) -> str:
        return f"{self.factor:g} × limit + {self.slack:g} s"


@dataclass(frozen=True)
class Headroom:
    """Time an engine keeps back from its limit: ``share × time_limit + seconds``."""

    share: float
    seconds: float

    def usable(self, time_limit: float) -> float:
        """The seconds of ``time_limit`` the engine may search (may be <= 0 for tiny limits)."""
        return time_limit * (1 - self.share) - self.seconds


#: The promise of the solver contract: a solve returns within this (the contract tests and
#: the bench runner's check of every stored row).
PROMISE = Overrun(1.1, 0.5)
#: When a back-end call that has not returned is stopped or abandoned (HiGHS's interrupt
#: callback and thread, CP-SAT's ``StopSearch`` timer): inside :data:`PROMISE`.
HARD_STOP = Overrun(1.05, 0.25)
#: When a bench executor kills a job that is still running (the defaults of
#: ``hard_factor``/``hard_slack`` in :mod:`mrta_opt.bench.executors`; the run is then an error).
KILL = Overrun(3.0, 30.0)
#: How long a bench claim on a job holds: past :data:`KILL`, so a live run's claim never
#: lapses while its job may still run (``mrta_opt.bench.store.claim_lease``).
LEASE = Overrun(KILL.factor, KILL.slack + 30.0)
#: What OR-Tools keeps back for building the model and reading the routes out.
ORTOOLS_HEADROOM = Headroom(0.03, 0.05)
#: What PyVRP keeps back for its exhaustive search on the last new best.
PYVRP_HEADROOM = Headroom(0.03, 0.03)
