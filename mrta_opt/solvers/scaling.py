"""Integer scaling for the integer-only VRP engines (OR-Tools routing, PyVRP), and the float
re-check every such engine's plan gets afterwards.

Money terms (arc costs ``distance_cost * leg``, rewards, activation costs) are multiplied by one
factor and rounded to the nearest integer: rounding to whole units lost the optimum on 11 of 30
tiny instances here, a factor of 1000 lost none. Capacity dimensions are scaled separately (each
its own power of ten, 1 when integral); demands round UP and capacities DOWN, so every plan that
fits in integers also fits in floats. A :class:`ScalingWarning` says when rounding may change
which plan is best (money) or shuts out feasible plans (capacity).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from mrta_opt.errors import InputError
from mrta_opt.evaluator import route_value
from mrta_opt.instance import Instance
from mrta_opt.tolerances import INTEGRAL_TOL, MONEY_TOL

#: Default factor for money and distance terms.
MONEY_SCALE = 1000.0
#: Largest per-dimension factor tried for fractional demands / capacities.
MAX_DEMAND_SCALE = 10**6
#: Largest magnitude allowed for one scaled term (PyVRP's MAX_VALUE is 2**44; sums stay in int64).
MAX_INT = 2**40
#: What the engines' int64 arithmetic holds: a term, a plan's summed terms, or a demand sum
#: beyond it is refused (:class:`InputError`) instead of wrapping round in the cast.
INT64_MAX = 2**63 - 1


class ScalingWarning(UserWarning):
    """Integer scaling of an instance lost precision."""


@dataclass(frozen=True, eq=False)
class ScaledInstance:
    """Integer copies of an instance's terms.

    Shapes: ``start_task [m, n]`` (robot start -> task, also task -> start on the return leg),
    ``task_task [n, n]``, ``activation [m]``, ``reward [n]``, ``demand [n, K]``,
    ``capacity [m, K]``; ``demand_scale [K]`` is each capacity dimension's factor.
    """

    scale: float
    start_task: np.ndarray
    task_task: np.ndarray
    activation: np.ndarray
    reward: np.ndarray
    demand: np.ndarray
    capacity: np.ndarray
    demand_scale: np.ndarray
    #: Upper bound on |scaled objective / scale - true objective| over all plans.
    money_error: float

    def unscale(self, value: float) -> float:
        return float(value) / self.scale


def _int64(y: np.ndarray, field, scale: float) -> np.ndarray:
    """``y`` (already rounded) as int64; :class:`InputError` naming ``field(index)`` for a value
    that does not fit (the cast would wrap it round: OR-Tools then aborts the process)."""
    big = np.argwhere(~(np.abs(y) <= INT64_MAX))  # NaN and inf too
    if len(big):
        at = tuple(int(x) for x in big[0])
        raise InputError(
            field(at),
            f"scaled by {scale:g} for the integer engine it is {float(y[at]):.3g}, "
            f"beyond int64 ({INT64_MAX:.3g}); use a smaller scale or smaller values",
        )
    return y.astype(np.int64)


def _round_money(x: np.ndarray, scale: float, field) -> tuple[np.ndarray, float]:
    """Rounded scaled values and the largest absolute rounding error in original units."""
    y = np.asarray(x, dtype=float) * scale
    r = np.rint(y)
    err = float(np.abs(r - y).max(initial=0.0)) / scale if np.isfinite(r).all() else math.inf
    return _int64(r, field, scale), err


def _dimension_scale(values: np.ndarray) -> int:
    """Smallest power of ten (<= MAX_DEMAND_SCALE) that makes every value integral."""
    f = 1
    while f < MAX_DEMAND_SCALE:
        y = values * f
        if np.all(np.abs(y - np.rint(y)) <= INTEGRAL_TOL * np.maximum(1.0, np.abs(y))):
            return f
        f *= 10
    return f


def _exact_scale(values: list[np.ndarray], scale: float) -> float:
    """The smallest power of ten below ``scale`` at which all values are integers, else ``scale``.

    Small integers keep engines' own tuning (e.g. PyVRP's penalties) in its usual range.
    """
    f = 1.0
    while f < scale:
        if all(np.all(np.abs(v * f - np.rint(v * f)) <= INTEGRAL_TOL * np.maximum(1.0, np.abs(v * f))) for v in values):
            return f
        f *= 10.0
    return float(scale)


def scale_instance(
    instance: Instance, scale: float = MONEY_SCALE, tol: float = MONEY_TOL, *, exact: bool = True
) -> ScaledInstance:
    """Integer terms of ``instance``; warns (:class:`ScalingWarning`) when precision is lost.

    ``scale`` is the factor for money terms; with ``exact`` a smaller power of ten is used
    when it already represents every term exactly (e.g. VRPLIB's rounded distances).
    """
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a positive finite number, got {scale}")
    m, n, k = instance.m, instance.n, instance.k
    dc = instance.distance_cost
    if exact:
        scale = _exact_scale(
            [dc * instance.robot_task_dist, dc * instance.task_task_dist, instance.activation_cost, instance.reward],
            scale,
        )
    start_task, e_st = _round_money(
        dc * instance.robot_task_dist, scale, lambda a: f"distance_cost x leg robots[{a[0]}] - tasks[{a[1]}]"
    )
    task_task, e_tt = _round_money(
        dc * instance.task_task_dist, scale, lambda a: f"distance_cost x leg tasks[{a[0]}] - tasks[{a[1]}]"
    )
    activation, e_act = _round_money(instance.activation_cost, scale, lambda a: f"robots[{a[0]}].activation_cost")
    reward_s = np.asarray(instance.reward) * scale
    reward = _int64(np.rint(reward_s), lambda a: f"tasks[{a[0]}].reward", scale)
    # every plan's integer objective must fit too: at most n + m legs, every reward and activation
    worst = (
        (n + m) * float(max(np.abs(start_task).max(initial=0), np.abs(task_task).max(initial=0)))
        + float(np.abs(reward).sum(dtype=float))
        + float(np.abs(activation).sum(dtype=float))
    )
    if worst > INT64_MAX:
        raise InputError(
            "instance",
            f"scaled by {scale:g} for the integer engine a plan's terms could sum "
            f"to {worst:.3g}, beyond int64 ({INT64_MAX:.3g}); use a smaller scale or smaller values",
        )
    # A plan has at most n + m legs, each rounded independently, plus its rewards and activations.
    money_error = (n + m) * max(e_st, e_tt) + float(np.abs(reward - reward_s).sum()) / scale + m * e_act
    ref = max(float(instance.reward.sum()), 1.0 / scale)
    if money_error > tol * ref:
        warnings.warn(
            f"integer scaling by {scale:g} may change the best plan of {instance.name or 'the instance'}: "
            f"objective error up to {money_error:.3g} ({money_error / ref:.2%} of the total reward); "
            "use a larger scale",
            ScalingWarning,
            stacklevel=2,
        )
    biggest = max(int(np.abs(a).max(initial=0)) for a in (start_task, task_task, activation, reward))
    if biggest > MAX_INT:
        warnings.warn(
            f"integer scaling by {scale:g} gives terms up to {biggest}, beyond {MAX_INT}; "
            "the engine may overflow — use a smaller scale",
            ScalingWarning,
            stacklevel=2,
        )

    demand = np.zeros((n, k), dtype=np.int64)
    capacity = np.zeros((m, k), dtype=np.int64)
    dscale = np.ones(k, dtype=np.int64)
    lossy: list[str] = []
    for kk in range(k):
        d, c = instance.demand[:, kk], instance.capacity[:, kk]
        f = _dimension_scale(np.concatenate([d, c]))
        dscale[kk] = f
        dd = np.ceil(d * f - INTEGRAL_TOL * np.maximum(1.0, d * f))
        cc = np.floor(c * f + INTEGRAL_TOL * np.maximum(1.0, c * f))
        res = instance.resources[kk]
        dd = _int64(dd, lambda a, kk=kk: f"tasks[{a[0]}].demand[{kk}]", f)
        cc = _int64(cc, lambda a, kk=kk: f"robots[{a[0]}].capacity[{kk}]", f)
        if float(dd.sum(dtype=float)) > INT64_MAX:
            raise InputError(
                f"resources[{kk}]",
                f"{res!r}: the demands scaled by {f} sum past int64 ({INT64_MAX:.3g}); use smaller values",
            )
        if np.any(np.abs(dd - d * f) > INTEGRAL_TOL * np.maximum(1.0, d * f)) or np.any(
            np.abs(cc - c * f) > INTEGRAL_TOL * np.maximum(1.0, c * f)
        ):
            lossy.append(instance.resources[kk])
        demand[:, kk], capacity[:, kk] = dd, cc
    if lossy:
        warnings.warn(
            f"demands/capacities of resources {lossy} are not integral at factor "
            f"{MAX_DEMAND_SCALE}; demands were rounded up and capacities down, so some "
            "feasible plans are excluded",
            ScalingWarning,
            stacklevel=2,
        )
    return ScaledInstance(
        scale=float(scale),
        start_task=start_task,
        task_task=task_task,
        activation=activation,
        reward=reward,
        demand=demand,
        capacity=capacity,
        demand_scale=dscale,
        money_error=money_error,
    )


def drop_unprofitable(instance: Instance, routes: Sequence[Sequence[int]]) -> tuple[tuple[int, ...], ...]:
    """Routes re-scored in float; a route whose true value (eq. 4) is negative becomes empty.

    Integer rounding can make a route look worth opening when it is not; an empty route is
    always feasible and worth 0, so dropping it can only raise the objective.
    """
    out = [tuple(int(j) for j in r) for r in routes]
    out += [()] * (instance.m - len(out))
    return tuple(r if r and route_value(instance, i, r) >= 0.0 else () for i, r in enumerate(out))
