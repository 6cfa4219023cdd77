"""The shared local search: intra-route polish and inter-route moves, all capacity-safe.

Neighbourhoods, scanned in this order on every pass until a pass changes nothing (or the
deadline passes), one module each:

1. polish — inside each changed route: the exact order for up to 4 tasks, else 2-opt and
   or-opt (:mod:`mrta_opt.routes.polish`);
2. :mod:`.drop`; 3. :mod:`.add`, then :mod:`.grow`; 4. :mod:`.relocate`; 5. :mod:`.swap`;
6. :mod:`.eject`; 7. :mod:`.reselect`; 8. :mod:`.open_robot`; 9. :mod:`.close_route`.

Scans are first-improvement over tasks (each improving move is applied at once) and
best-improvement over where a task goes. Every accepted move is re-scored exactly on the
routes it touches and kept only when the total strictly improves (by more than ``EPS``,
:meth:`SearchState.commit`), so the search never worsens a plan and stops.
"""

from __future__ import annotations

from typing import Sequence

from mrta_opt.routes.insertion import DeadlineReached
from mrta_opt.routes.kit import RouteKit
from mrta_opt.routes.search.add import add
from mrta_opt.routes.search.close_route import close_route
from mrta_opt.routes.search.drop import drop
from mrta_opt.routes.search.eject import eject
from mrta_opt.routes.search.grow import grow
from mrta_opt.routes.search.open_robot import open_robot
from mrta_opt.routes.search.relocate import relocate
from mrta_opt.routes.search.reselect import reselect
from mrta_opt.routes.search.state import LocalSearchParams, SearchState
from mrta_opt.routes.search.swap import swap


class LocalSearch:
    """Improve index routes of one instance to a local optimum of the moves above."""

    def __init__(self, kit: RouteKit, params: LocalSearchParams | None = None):
        self.kit = kit
        self.params = params or LocalSearchParams()

    def run(self, routes: Sequence[Sequence[int]], deadline: float | None = None) -> list[list[int]]:
        """Local optimum reached from the feasible plan ``routes`` (or the best found when
        ``deadline``, a ``time.perf_counter()`` value, passes). Raises ValueError for an
        infeasible start."""
        if not self.kit.feasible(routes):
            raise ValueError("local search needs a feasible start (each task once, within capacity)")
        p = self.params
        s = SearchState(self.kit, p, routes, float("inf") if deadline is None else deadline)
        optional = (
            (p.grow, grow),
            (True, relocate),
            (p.swap, swap),
            (p.eject, eject),
            (p.reselect, reselect),
            (p.open_robot, open_robot),
            (p.close_route, close_route),
        )
        moves = [drop, add] + [move for on, move in optional if on]
        try:
            for _ in range(p.max_passes):
                changed = s.polish_dirty()
                for move in moves:
                    if s.late():
                        break
                    changed |= move(s)
                if not changed or s.late():
                    break
        except DeadlineReached:  # a polish or an ordering cut short: nothing half-applied
            pass
        return [list(r) for r in s.routes]


def improve(
    kit: RouteKit,
    routes: Sequence[Sequence[int]],
    deadline: float | None = None,
    params: LocalSearchParams | None = None,
) -> list[list[int]]:
    """Convenience wrapper: ``LocalSearch(kit, params).run(routes, deadline)``."""
    return LocalSearch(kit, params).run(routes, deadline)
