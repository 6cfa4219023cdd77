"""Small deterministic solvers for runner tests (module-level classes so spawned workers and
Ray workers can unpickle them). Not registered: the runner takes solver objects directly."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

from mrta_opt.budget import PROMISE
from mrta_opt.evaluator import fits, route_value
from mrta_opt.solvers.base import SolveResult, Trace, empty_routes


@dataclass(frozen=True)
class NoParams:
    pass


class GreedyTestSolver:
    """Tasks by decreasing reward, each appended to the robot where it adds most value."""

    name = "test-greedy"
    description = "deterministic greedy append (tests only)"
    params_type = NoParams
    warm_start = False

    def supports(self, instance):
        return None

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        trace = Trace(instance)
        routes = [list(r) for r in empty_routes(instance)]
        trace.offer(routes)
        for j in sorted(range(instance.n), key=lambda j: (-instance.reward[j], j)):
            best, gain = None, 1e-12
            for i in range(instance.m):
                cand = routes[i] + [j]
                if fits(instance, i, cand):
                    g = route_value(instance, i, cand) - route_value(instance, i, routes[i])
                    if g > gain:
                        best, gain = i, g
            if best is not None:
                routes[best].append(j)
                trace.offer(routes)
        return trace.result()


class SlowSolver(GreedyTestSolver):
    """Greedy after a fixed pause (a stand-in for a solver that uses its time)."""

    name = "test-slow"
    pause = 0.25

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        time.sleep(min(self.pause, time_limit))
        return super().solve(instance, time_limit=time_limit, seed=seed)


class EmptySolver(GreedyTestSolver):
    name = "test-empty"

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        return SolveResult(routes=empty_routes(instance))


class RefusingSolver(GreedyTestSolver):
    name = "test-refuse"

    def supports(self, instance):
        return f"n={instance.n} > 5" if instance.n > 5 else None


class CrashingSolver(GreedyTestSolver):
    name = "test-crash"

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        raise RuntimeError("deliberate solver bug")


class DyingSolver(GreedyTestSolver):
    """Kills its own worker process (a segfault stand-in) on instances with n = 7."""

    name = "test-die"

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        if instance.n == 7:
            os._exit(3)
        return super().solve(instance, time_limit=time_limit, seed=seed)


class CheatingSolver(GreedyTestSolver):
    """Serves every task with robot 0 (capacity ignored) and claims optimality."""

    name = "test-cheat"

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        routes = [list(range(instance.n))] + [[] for _ in range(instance.m - 1)]
        return SolveResult(routes=tuple(map(tuple, routes)), optimal=True, bound=0.0)


class FakeExact(GreedyTestSolver):
    """Claims the greedy plan is optimal (for reference/certification tests)."""

    name = "test-fake-exact"

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        r = super().solve(instance, time_limit=time_limit, seed=seed)
        return SolveResult(routes=r.routes, optimal=True, bound=None, trace=r.trace)


class EmptyExact(GreedyTestSolver):
    """Claims the empty plan is optimal (a wrong proof, for integrity tests)."""

    name = "test-empty-exact"

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        return SolveResult(routes=empty_routes(instance), optimal=True)


class HangingSolver(GreedyTestSolver):
    """Ignores its time limit on instances with n = 7 (sleeps far beyond it)."""

    name = "test-hang"

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        if instance.n == 7:
            time.sleep(600)
        return super().solve(instance, time_limit=time_limit, seed=seed)


class OverrunSolver(GreedyTestSolver):
    """Greedy, returned well past its time limit (a solver that overruns, but not forever)."""

    name = "test-overrun"

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        time.sleep(PROMISE.allowed(time_limit) + 0.3)  # past the promise, short of the kill
        return super().solve(instance, time_limit=time_limit, seed=seed)
