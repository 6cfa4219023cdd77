"""The budget of a run, as objects (the shape of PyVRP's ``pyvrp/stop``): one small class each.

- :class:`MaxRuntime`: a time limit counted from a start; its ``deadline``, what is
  ``remaining()``, whether it ``expired()``, a share of it (``at``, ``share``, ``child``) and
  the named overrun rules applied to it (``kept_back``, ``hard_stop``). Every solver asks it
  instead of doing its own clock arithmetic; inner loops take its ``deadline`` (a
  ``time.perf_counter()`` value).
- :class:`MaxIterations`: an iteration, generation or solution limit.
- :class:`NoImprovement`: stop after so many calls without a better value.
- :class:`MultipleCriteria`: stop when any of them says so.
- :class:`Interrupted` (:mod:`.interrupt`): what a long step raises past its deadline
  (``interrupt.check(deadline)``), so the caller drops its partial result.

Each is validated once, where it is made (:class:`mrta_opt.errors.InputError` naming the
field), and each is a stopping criterion: ``criterion(value=None) -> bool``, True once the
run must stop. The overrun rules (how far past its limit a run may go, what an engine keeps
back for read-out) are named in :mod:`.overrun`.
"""

from __future__ import annotations

from mrta_opt.budget.criteria import MultipleCriteria
from mrta_opt.budget.improvement import NoImprovement
from mrta_opt.budget.interrupt import Interrupted
from mrta_opt.budget.iterations import MaxIterations
from mrta_opt.budget.overrun import HARD_STOP, KILL, LEASE, ORTOOLS_HEADROOM, PROMISE, PYVRP_HEADROOM, Headroom, Overrun
from mrta_opt.budget.runtime import MaxRuntime

__all__ = [
    "HARD_STOP",
    "KILL",
    "LEASE",
    "ORTOOLS_HEADROOM",
    "PROMISE",
    "PYVRP_HEADROOM",
    "Headroom",
    "Interrupted",
    "MaxIterations",
    "MaxRuntime",
    "MultipleCriteria",
    "NoImprovement",
    "Overrun",
]
