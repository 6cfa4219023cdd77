"""The shared local search: intra-route 2-opt / or-opt and inter-route moves, all capacity-safe.

Neighbourhoods, scanned in this order on every pass until a pass changes nothing (or the
deadline passes):

1. ``polish`` — inside each changed route: the exact order for up to 4 tasks, else 2-opt and
   or-opt (segments of 1–3, either direction);
2. ``drop`` — unserve a task whose reward is below the distance it costs (or a whole route
   whose value is negative);
3. ``add`` — insert an unserved task at its cheapest place (an idle robot pays activation);
   ``grow`` — extend an active route by a chain of unserved tasks that pays only as a whole
   (each may lose alone: e.g. a string of tasks leading away from the route);
4. ``relocate`` — move one task to its best place in another route;
5. ``swap`` — exchange two tasks of different routes, or a served task with an unserved one,
   each re-inserted at its best place;
6. ``eject`` — relocate with ejection: move a task into a full route, drop from it what no
   longer fits and re-home the dropped tasks elsewhere (capacity traps);
7. ``reselect`` — re-choose a route's tasks from its own plus the unserved ones, the way the
   decoder repairs capacity (a knapsack-style exchange of several tasks at once);
8. ``open`` — give an idle robot several tasks at once: its route is grown by greedy insertion
   of unserved tasks and tasks taken from other routes (best prefix of the growth, see
   :func:`grow_route`), and kept if the total improves.
   Activation costs trap one-task-at-a-time search (opening a robot for one task rarely pays,
   for several it may), which is why this move exists;
9. ``close`` — the reverse trap: empty one route into the other active routes (tasks that fit
   nowhere profitably become unserved) and save its activation cost.

Scans are first-improvement over tasks (each improving move is applied at once) and
best-improvement over where a task goes. Every accepted move is re-scored exactly on the
routes it touches and kept only when the total strictly improves (by more than ``EPS``), so the search never worsens a plan and stops.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

from mrta_opt.solvers.insertion import EPS, RouteKit


# ------------------------------------------------------------------ intra-route
def two_opt(kit: RouteKit, robot: int, route: Sequence[int]) -> list[int]:
    """First-improvement 2-opt on the fixed-endpoint path of ``robot`` (open or closed)."""
    path = [kit.start(robot), *route, kit.end(robot)]
    d = kit.dist
    last = len(path) - 2  # index of the last task
    improved = True
    while improved:
        improved = False
        for i in range(1, last):
            a, b = path[i - 1], path[i]
            dab = d[a][b]
            for j in range(i + 1, last + 1):
                c, e = path[j], path[j + 1]
                if d[a][c] + d[b][e] - dab - d[c][e] < -EPS:
                    path[i:j + 1] = path[i:j + 1][::-1]
                    improved = True
                    b = path[i]
                    dab = d[a][b]
    return path[1:-1]


def or_opt(kit: RouteKit, robot: int, route: Sequence[int], max_segment: int = 3) -> list[int]:
    """First-improvement or-opt: move a segment of 1..max_segment tasks elsewhere in the
    route, forwards or reversed."""
    path = [kit.start(robot), *route, kit.end(robot)]
    d = kit.dist
    improved = True
    while improved:
        improved = False
        ntask = len(path) - 2
        for s in range(1, min(max_segment, ntask - 1) + 1):
            for i in range(1, ntask - s + 2):
                p, q = path[i - 1], path[i + s]
                f, l = path[i], path[i + s - 1]
                gain = d[p][f] + d[l][q] - d[p][q]
                if gain <= EPS:
                    continue
                rest = path[:i] + path[i + s:]
                seg = path[i:i + s]
                for k in range(len(rest) - 1):
                    if k == i - 1:
                        continue  # its old place
                    x, y = rest[k], rest[k + 1]
                    dxy = d[x][y]
                    fwd = d[x][f] + d[l][y] - dxy
                    rev = d[x][l] + d[f][y] - dxy
                    if fwd - gain < -EPS and fwd <= rev:
                        path = rest[:k + 1] + seg + rest[k + 1:]
                        improved = True
                        break
                    if rev - gain < -EPS:
                        path = rest[:k + 1] + seg[::-1] + rest[k + 1:]
                        improved = True
                        break
                if improved:
                    break
            if improved:
                break
    return path[1:-1]


#: Routes up to this many tasks are ordered exactly, by trying every permutation.
EXACT_ORDER = 4


def exact_order(kit: RouteKit, robot: int, route: Sequence[int]) -> list[int]:
    """Shortest order of a short route (every permutation; ties keep the earlier one)."""
    d = kit.dist
    s, e = kit.start(robot), kit.end(robot)
    best, best_len = list(route), kit.length(robot, route)
    for perm in itertools.permutations(route):
        total, prev = 0.0, s
        for j in perm:
            total += d[prev][j]
            prev = j
        total += d[prev][e]
        if total < best_len - EPS:
            best, best_len = list(perm), total
    return best


def polish_route(kit: RouteKit, robot: int, route: Sequence[int]) -> list[int]:
    """Exact order for routes of up to ``EXACT_ORDER`` tasks, else 2-opt and or-opt
    alternately until neither shortens the path."""
    r = list(route)
    if len(r) <= EXACT_ORDER:
        return exact_order(kit, robot, r) if len(r) >= 2 else r
    while True:
        before = kit.length(robot, r)
        r = or_opt(kit, robot, two_opt(kit, robot, r))
        if kit.length(robot, r) > before - EPS:
            return r


def grow_route(kit: RouteKit, robot: int, route: Sequence[int], candidates: Iterable[int], *,
               load: Sequence[float] | None = None,
               extra_gain: Callable[[int], float | None] | None = None,
               on_pick: Callable[[int], None] | None = None,
               lookahead: int = 3) -> tuple[list[int], float, list[int]]:
    """Grow ``route`` by repeatedly inserting the candidate of best marginal value
    (``reward - distance_cost * added length`` plus ``extra_gain(c)``; None rules c out),
    negative values included, so that chains of tasks that only pay together are found; it
    stops at capacity or ``lookahead`` insertions past the best prefix so far.

    Returns (route at the best prefix, its summed gain, tasks picked in that prefix, in
    order); the empty prefix (gain 0) when nothing helps. ``on_pick(c)`` is told each pick.
    """
    route = list(route)
    load = list(load) if load is not None else kit.load(route)
    pool = sorted(set(candidates) - set(route))
    picked: list[int] = []
    total, best_total = 0.0, 0.0
    best: tuple[list[int], list[int]] = (list(route), [])
    since = 0
    while pool:
        bg, pick = -math.inf, None
        for c in pool:
            if not kit.fits_with(robot, load, c):
                continue
            extra = 0.0
            if extra_gain is not None:
                e = extra_gain(c)
                if e is None:
                    continue
                extra = e
            ins, pos = kit.best_insertion(robot, route, c)
            g = kit.reward[c] - kit.dc * ins + extra
            if g > bg:
                bg, pick = g, (c, pos)
        if pick is None:
            break
        c, pos = pick
        route.insert(pos, c)
        pool.remove(c)
        picked.append(c)
        load = [x + y for x, y in zip(load, kit.demand[c])]
        if on_pick is not None:
            on_pick(c)
        total += bg
        if total > best_total + EPS:
            best_total, best, since = total, (list(route), list(picked)), 0
        else:
            since += 1
            if since > lookahead:
                break
    return best[0], best_total, best[1]


# ------------------------------------------------------------------ inter-route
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


class LocalSearch:
    """Improve index routes of one instance to a local optimum of the moves above."""

    def __init__(self, kit: RouteKit, params: LocalSearchParams = LocalSearchParams()):
        self.kit = kit
        self.params = params

    # -- state
    def _load_state(self, routes: Sequence[Sequence[int]]) -> None:
        kit = self.kit
        self.routes = [list(r) for r in routes] + [[] for _ in range(kit.m - len(routes))]
        self.owner = [-1] * kit.n
        for i, r in enumerate(self.routes):
            for j in r:
                self.owner[j] = i
        self.loads = [kit.load(r) for r in self.routes]
        self.vals = [kit.value(i, r) for i, r in enumerate(self.routes)]
        self.dirty = set(range(kit.m))

    def _commit(self, changes: dict[int, list[int]], polish: bool = True) -> bool:
        """Apply new routes for some robots if the total strictly improves."""
        kit = self.kit
        if polish:
            changes = {i: polish_route(kit, i, r) for i, r in changes.items()}
        new_vals = {i: kit.value(i, r) for i, r in changes.items()}
        if sum(new_vals.values()) <= sum(self.vals[i] for i in changes) + EPS:
            return False
        for i, r in changes.items():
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

    def _removal_delta(self, robot: int, route: Sequence[int], pos: int) -> float:
        if len(route) == 1:
            return -self.kit.value(robot, route)
        j = route[pos]
        return -self.kit.reward[j] + self.kit.dc * self.kit.removal_saving(robot, route, pos)

    def _insert_delta(self, robot: int, route: Sequence[int], task: int) -> tuple[float, int]:
        kit = self.kit
        ins, pos = kit.best_insertion(robot, route, task)
        delta = kit.reward[task] - kit.dc * ins
        if not route:
            delta -= kit.act[robot]
        return delta, pos

    # -- driver
    def run(self, routes: Sequence[Sequence[int]], deadline: float | None = None) -> list[list[int]]:
        """Local optimum reached from the feasible plan ``routes`` (or the best found when
        ``deadline``, a ``time.perf_counter()`` value, passes). Raises ValueError for an
        infeasible start."""
        if not self.kit.feasible(routes):
            raise ValueError("local search needs a feasible start (each task once, within capacity)")
        self._load_state(routes)
        self.deadline = float("inf") if deadline is None else deadline
        moves = [self._drop, self._add]
        if self.params.grow:
            moves.append(self._grow)
        moves.append(self._relocate)
        if self.params.swap:
            moves.append(self._swap)
        if self.params.eject:
            moves.append(self._eject)
        if self.params.reselect:
            moves.append(self._reselect)
        if self.params.open_robot:
            moves.append(self._open)
        if self.params.close_route:
            moves.append(self._close)
        for _ in range(self.params.max_passes):
            changed = self._polish()
            for move in moves:
                if self._late():
                    break
                changed |= move()
            if not changed or self._late():
                break
        return [list(r) for r in self.routes]

    def _late(self) -> bool:
        return time.perf_counter() > self.deadline

    def _polish(self) -> bool:
        changed = False
        for i in sorted(self.dirty):
            r = self.routes[i]
            if len(r) >= 2:
                new = polish_route(self.kit, i, r)
                if new != r:
                    self.routes[i] = new
                    self.vals[i] = self.kit.value(i, new)
                    changed = True
        self.dirty.clear()
        return changed

    # -- neighbourhoods (each returns whether it changed anything)
    def _drop(self) -> bool:
        changed = False
        for i in range(self.kit.m):
            r = self.routes[i]
            if r and self.vals[i] < -EPS:
                changed |= self._commit({i: []}, polish=False)
                continue
            pos = 0
            while pos < len(self.routes[i]):
                r = self.routes[i]
                if self._removal_delta(i, r, pos) > EPS:
                    if self._commit({i: r[:pos] + r[pos + 1:]}, polish=False):
                        changed = True
                        continue
                pos += 1
        return changed

    def _add(self) -> bool:
        kit = self.kit
        changed = False
        for j in range(kit.n):
            if self.owner[j] >= 0:
                continue
            if self._late():
                break
            choice = self._best_insertion(j)
            if choice is not None:
                i, pos = choice
                r = self.routes[i]
                changed |= self._commit({i: r[:pos] + [j] + r[pos:]}, polish=False)
        return changed

    def _best_insertion(self, j: int, gain: float = 0.0, skip: int = -1) -> tuple[int, int] | None:
        """(robot, position) of the insertion of task ``j`` whose value change plus ``gain``
        (what removing ``j`` from its route saves, for a relocation) is largest and above EPS;
        None if none is. Robot ``skip`` is not tried."""
        kit = self.kit
        best, choice = EPS, None
        for i in range(kit.m):
            if i == skip or not kit.fits_with(i, self.loads[i], j):
                continue
            delta, pos = self._insert_delta(i, self.routes[i], j)
            if gain + delta > best:
                best, choice = gain + delta, (i, pos)
        return choice

    def _relocate(self) -> bool:
        kit = self.kit
        changed = False
        for j in range(kit.n):
            a = self.owner[j]
            if a < 0:
                continue
            if self._late():
                break
            ra = self.routes[a]
            pa = ra.index(j)
            choice = self._best_insertion(j, gain=self._removal_delta(a, ra, pa), skip=a)
            if choice is not None:
                b, pos = choice
                rb = self.routes[b]
                changed |= self._commit({a: ra[:pa] + ra[pa + 1:], b: rb[:pos] + [j] + rb[pos:]},
                                        polish=False)
        return changed

    def _fits_swap(self, robot: int, out: int, into: int) -> bool:
        kit = self.kit
        load, cap, dout, din = self.loads[robot], kit.cap[robot], kit.demand[out], kit.demand[into]
        return all(load[k] - dout[k] + din[k] <= cap[k] for k in range(kit.k))

    def _swap(self) -> bool:
        kit = self.kit
        changed = False
        for j in range(kit.n):
            a = self.owner[j]
            if a < 0:
                continue
            if self._late():
                break
            for u in range(kit.n):
                if self.owner[j] != a:
                    break  # j has moved by an earlier swap
                if u == j:
                    continue
                b = self.owner[u]
                if b == a or (b >= 0 and u < j):
                    continue  # same route, or a served pair already tried as (u, j)
                if not self._fits_swap(a, j, u):
                    continue
                ra = self.routes[a]
                ra_wo = [x for x in ra if x != j]
                _, pos = kit.best_insertion(a, ra_wo, u)
                new_a = ra_wo[:pos] + [u] + ra_wo[pos:]
                changes = {a: new_a}
                if b >= 0:
                    if not self._fits_swap(b, u, j):
                        continue
                    rb_wo = [x for x in self.routes[b] if x != u]
                    _, pos = kit.best_insertion(b, rb_wo, j)
                    changes[b] = rb_wo[:pos] + [j] + rb_wo[pos:]
                gain = sum(kit.value(i, r) for i, r in changes.items()) - sum(self.vals[i] for i in changes)
                if gain > EPS:
                    changed |= self._commit(changes, polish=False)
        return changed

    def _eject(self) -> bool:
        """Relocate-with-ejection: put task j into a full route b, drop from b what no longer
        fits (worst value per unit of overloaded resource first, see
        :meth:`RouteKit.drop_to_fit`), re-home the dropped tasks in other active routes where
        they gain, leave the rest unserved. Escapes the capacity traps a greedy start leaves
        (a robot full in one resource with the wrong tasks)."""
        kit = self.kit
        changed = False
        for j in range(kit.n):
            if self._late():
                break
            dj = kit.demand[j]
            a = self.owner[j]
            targets = []
            for b in range(kit.m):
                rb = self.routes[b]
                if b == a or not rb or kit.fits_with(b, self.loads[b], j):
                    continue  # idle targets are `open`'s, roomy ones `relocate`'s and `add`'s
                if any(x > c for x, c in zip(dj, kit.cap[b])):
                    continue  # j alone is too big for b
                targets.append((*kit.best_insertion(b, rb, j), b))
            # only the routes where j is cheapest to insert: the move's cost is in the re-homing
            for _, pos, b in sorted(targets)[:self.params.eject_targets]:
                if self.owner[j] != a:
                    break  # j has moved
                rb = self.routes[b]
                new_b = kit.drop_to_fit(b, rb[:pos] + [j] + rb[pos:], keep=j)
                kept = set(new_b)
                changes = {b: new_b}
                if a >= 0:
                    changes[a] = [x for x in self.routes[a] if x != j]
                loads: dict[int, list[float]] = {}
                ejected = sorted((x for x in rb if x not in kept), key=lambda x: (-kit.reward[x], x))
                for e in ejected:
                    best, pick = 0.0, None
                    for c in range(kit.m):
                        rc = changes.get(c, self.routes[c])
                        if c == b or not rc:
                            continue
                        lc = loads.get(c)
                        if lc is None:
                            lc = kit.load(rc) if c in changes else self.loads[c]
                        if not kit.fits_with(c, lc, e):
                            continue
                        ins, p = kit.best_insertion(c, rc, e)
                        g = kit.reward[e] - kit.dc * ins
                        if g > best:
                            best, pick = g, (c, p)
                    if pick is not None:
                        c, p = pick
                        rc = changes.get(c, self.routes[c])
                        lc = loads.get(c) or (kit.load(rc) if c in changes else self.loads[c])
                        changes[c] = rc[:p] + [e] + rc[p:]
                        loads[c] = [x + y for x, y in zip(lc, kit.demand[e])]
                gain = sum(kit.value(i, r) for i, r in changes.items()) - sum(self.vals[i] for i in changes)
                if gain > EPS:
                    changed |= self._commit(changes, polish=False)
        return changed

    def _reselect(self) -> bool:
        """Re-choose an active route's tasks from its own and the unserved ones: insert every
        unserved task that would gain on its own, then drop what breaks capacity (worst value
        per overloaded resource first) and what loses money; keep the result if the route is
        worth more. Dropped tasks become unserved (others may pick them up)."""
        kit = self.kit
        changed = False
        for b in range(kit.m):
            rb = self.routes[b]
            if not rb or self._late():
                continue
            extra = [u for u in range(kit.n) if self.owner[u] < 0
                     and kit.fits_with(b, [0.0] * kit.k, u)
                     and kit.reward[u] - kit.dc * kit.best_insertion(b, rb, u)[0] > 0.0]
            if not extra:
                continue
            new = kit.drop_to_fit(b, kit.cheapest_insertion(b, rb + extra))
            new = polish_route(kit, b, new)
            while new:
                nets = kit.nets(b, new)
                worst = min(nets)
                if worst >= -EPS:
                    break
                new.pop(nets.index(worst))
            if kit.value(b, new) > self.vals[b] + EPS:
                changed |= self._commit({b: new})
        return changed

    def _open(self) -> bool:
        kit = self.kit
        changed = False
        for i in range(kit.m):
            if self.routes[i] or self._late():
                continue
            touched: dict[int, list[int]] = {}

            def steal_gain(c: int) -> float | None:
                src = self.owner[c]
                if src < 0:
                    return 0.0
                rs = touched.get(src, self.routes[src])
                return self._removal_delta(src, rs, rs.index(c))

            def steal(c: int) -> None:
                src = self.owner[c]
                if src >= 0:
                    touched[src] = [x for x in touched.get(src, self.routes[src]) if x != c]

            new, gain, picked = grow_route(kit, i, [], range(kit.n), extra_gain=steal_gain,
                                           on_pick=steal, lookahead=self.params.lookahead)
            if new and gain - kit.act[i] > EPS:
                taken = set(picked)
                changes = {src: [x for x in self.routes[src] if x not in taken]
                           for src in {self.owner[c] for c in picked} if src >= 0}
                changes[i] = new
                changed |= self._commit(changes)
        return changed

    def _grow(self) -> bool:
        """Extend active routes by chains of unserved tasks (each may lose alone, the chain
        must win)."""
        kit = self.kit
        changed = False
        for i in range(kit.m):
            if not self.routes[i] or self._late():
                continue
            free = [j for j in range(kit.n) if self.owner[j] < 0]
            if not free:
                break
            new, gain, _ = grow_route(kit, i, self.routes[i], free, load=self.loads[i],
                                      lookahead=self.params.lookahead)
            if gain > EPS:
                changed |= self._commit({i: new})
        return changed

    def _close(self) -> bool:
        kit = self.kit
        changed = False
        for a in range(kit.m):
            if not self.routes[a] or self._late():
                continue
            others = {b: list(self.routes[b]) for b in range(kit.m) if b != a and self.routes[b]}
            if not others:
                continue
            loads = {b: list(self.loads[b]) for b in others}
            total = -self.vals[a]
            for j in self.routes[a]:
                best, pick = 0.0, None
                for b, rb in others.items():
                    if not kit.fits_with(b, loads[b], j):
                        continue
                    ins, pos = kit.best_insertion(b, rb, j)
                    g = kit.reward[j] - kit.dc * ins
                    if g > best:
                        best, pick = g, (b, pos)
                if pick is not None:
                    b, pos = pick
                    others[b].insert(pos, j)
                    loads[b] = [x + y for x, y in zip(loads[b], kit.demand[j])]
                    total += best
            if total > EPS:
                changes = {b: r for b, r in others.items() if r != self.routes[b]}
                changes[a] = []
                changed |= self._commit(changes)
        return changed


def improve(kit: RouteKit, routes: Sequence[Sequence[int]], deadline: float | None = None,
            params: LocalSearchParams = LocalSearchParams()) -> list[list[int]]:
    """Convenience wrapper: ``LocalSearch(kit, params).run(routes, deadline)``."""
    return LocalSearch(kit, params).run(routes, deadline)
