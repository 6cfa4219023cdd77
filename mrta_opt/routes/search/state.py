"""The local search's state: routes, task owners, loads and values, and the one commit rule
(a change is applied only when it strictly improves the total, by more than EPS)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Sequence

from mrta_opt.routes.kit import RouteKit
from mrta_opt.tolerances import EPS


@dataclass(frozen=True)
class LocalSearchParams:
    """Which neighbourhoods run and how long the search may go on."""

    swap: bool = True
    eject: bool = True
    #: ``eject`` tries each task in this many full routes (those where it inserts cheapest).
    eject_targets: int = 4
    reselect: bool = True
    grow: bool = True
    open_robot: bool = True
    close_route: bool = True
    #: Growth moves go on this many insertions past the best prefix seen before giving up.
    lookahead: int = 3
    #: Upper limit on full passes over all neighbourhoods (a pass with no change ends anyway).
    max_passes: int = 1000


class SearchState:
    """One plan under improvement (``routes`` feasible throughout)."""

    def __init__(self, kit: RouteKit, params: LocalSearchParams, routes: Sequence[Sequence[int]], deadline: float):
        self.kit = kit
        self.params = params
        self.deadline = deadline
        self.routes = [list(r) for r in routes] + [[] for _ in range(kit.m - len(routes))]
        self.owner = [-1] * kit.n
        for i, r in enumerate(self.routes):
            for j in r:
                self.owner[j] = i
        self.loads = [kit.load(r) for r in self.routes]
        self.vals = [kit.value(i, r) for i, r in enumerate(self.routes)]
        self.dirty = set(range(kit.m))

    def late(self) -> bool:
        return time.perf_counter() > self.deadline

    def commit(self, changes: dict[int, list[int]], polish: bool = True) -> bool:
        """Apply new routes for some robots if the total strictly improves."""
        kit = self.kit
        if polish:
            changes = {i: kit.polish(i, r, self.deadline) for i, r in changes.items()}
        new_vals = {i: kit.value(i, r) for i, r in changes.items()}
        if sum(new_vals.values()) <= sum(self.vals[i] for i in changes) + EPS:
            return False
        for i in changes:
            for j in self.routes[i]:
                if self.owner[j] == i:
                    self.owner[j] = -1
        for i, r in changes.items():
            for j in r:
                self.owner[j] = i
            self.routes[i] = r
            self.loads[i] = kit.load(r)
            self.vals[i] = new_vals[i]
            self.dirty.add(i)
        return True

    def polish_dirty(self) -> bool:
        """Re-polish the routes changed since the last call; whether any order changed."""
        changed = False
        for i in sorted(self.dirty):
            r = self.routes[i]
            if len(r) >= 2:
                new = self.kit.polish(i, r, self.deadline)
                if new != r:
                    self.routes[i] = new
                    self.vals[i] = self.kit.value(i, new)
                    changed = True
        self.dirty.clear()
        return changed

    def removal_delta(self, robot: int, route: Sequence[int], pos: int) -> float:
        if len(route) == 1:
            return -self.kit.value(robot, route)
        j = route[pos]
        return -self.kit.reward[j] + self.kit.dc * self.kit.removal_saving(robot, route, pos)

    def insert_delta(self, robot: int, route: Sequence[int], task: int) -> tuple[float, int]:
        kit = self.kit
        ins, pos = kit.best_insertion(robot, route, task)
        delta = kit.reward[task] - kit.dc * ins
        if not route:
            delta -= kit.act[robot]
        return delta, pos

    def best_insertion(self, j: int, gain: float = 0.0, skip: int = -1) -> tuple[int, int] | None:
        """(robot, position) of the insertion of task ``j`` whose value change plus ``gain``
        (what removing ``j`` from its route saves, for a relocation) is largest and above EPS;
        None if none is. Robot ``skip`` is not tried."""
        kit = self.kit
        best, choice = EPS, None
        for i in range(kit.m):
            if i == skip or not kit.fits_with(i, self.loads[i], j):
                continue
            delta, pos = self.insert_delta(i, self.routes[i], j)
            if gain + delta > best:
                best, choice = gain + delta, (i, pos)
        return choice

    def best_rehome(
        self, changes: dict[int, list[int]], loads: dict[int, list[float]], task: int, skip: int = -1
    ) -> tuple[float, tuple[int, int] | None]:
        """(gain, (robot, position)) of the most valuable insertion of ``task`` into an active
        route other than ``skip``, routes and loads as ``changes``/``loads`` leave them
        (gain = reward - distance cost of the insertion; None when no gain is positive)."""
        kit = self.kit
        best, pick = 0.0, None
        for c in range(kit.m):
            rc = changes.get(c, self.routes[c])
            if c == skip or not rc:
                continue
            lc = loads.get(c)
            if lc is None:
                lc = kit.load(rc) if c in changes else self.loads[c]
            if not kit.fits_with(c, lc, task):
                continue
            ins, p = kit.best_insertion(c, rc, task)
            g = kit.reward[task] - kit.dc * ins
            if g > best:
                best, pick = g, (c, p)
        return best, pick

    def gain(self, changes: dict[int, list[int]]) -> float:
        """Value change of the plan if ``changes`` were applied."""
        return sum(self.kit.value(i, r) for i, r in changes.items()) - sum(self.vals[i] for i in changes)
