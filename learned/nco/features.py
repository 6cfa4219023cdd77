"""Node features of one instance, normalised per instance (never per round).

Scales: positions / S with S = max(map width, map height); demands and capacities / the
fleet's largest capacity per resource; rewards, activation costs and distance costs in
value units (/ V, V = the largest task reward). Times / T (T = the horizon, else the latest
arrival or release, else 1). K is padded to :data:`K_MAX` with zero demand and unit capacity.

Distances are the instance's own (``robot_task_dist`` / ``task_task_dist``, which honour
``distance_rounding``), converted to value units, so the reward the model is trained on is
exactly eq. 4 / V. Distance also has its own scale, apart from its price: leg lengths / S
(``len_rt``, ``len_tt``, in [0, √2] on any map) and the unit price as ``log(1 + c·S/V)`` in the
node features, so CVRPLIB maps and cost-heavy families stay in the range training saw.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrta_opt.errors import InputError
from mrta_opt.instance import Instance

K_MAX = 4
#: features per task: x, y, demand (K_MAX), reward, release, distance-cost scale, closed-route flag
TASK_DIM = 2 + K_MAX + 1 + 1 + 2
#: features per robot: x, y, capacity (K_MAX), activation cost, arrival, deployed, + the 2 globals
ROBOT_DIM = 2 + K_MAX + 1 + 1 + 1 + 2

#: the 8 isometries of the plane used for augmentation (POMO): (swap x/y, flip x, flip y)
DIHEDRAL = (
    (False, False, False),
    (True, False, False),
    (False, True, False),
    (False, False, True),
    (False, True, True),
    (True, True, False),
    (True, False, True),
    (True, True, True),
)


@dataclass(frozen=True)
class Encoded:
    """One instance as arrays (float32): model inputs and the reward terms in value units."""

    task: np.ndarray  # [n, TASK_DIM]
    robot: np.ndarray  # [m, ROBOT_DIM]
    demand: np.ndarray  # [n, K_MAX] / fleet max
    capacity: np.ndarray  # [m, K_MAX] / fleet max
    reward: np.ndarray  # [n] / V
    activation: np.ndarray  # [m] / V
    leg_rt: np.ndarray  # [m, n] distance cost of robot start -> task, / V
    leg_tt: np.ndarray  # [n, n] distance cost task -> task, / V
    len_rt: np.ndarray  # [m, n] leg length robot start -> task, / S
    len_tt: np.ndarray  # [n, n] leg length task -> task, / S
    closed: bool  # return_to_start
    value_scale: float  # V


def supports(instance: Instance) -> str | None:
    if instance.k > K_MAX:
        return f"nco handles K <= {K_MAX} resources (instance has K = {instance.k})"
    if instance.n < 1 or instance.m < 1:
        return "nco needs at least one task and one robot"
    return None


def encode(instance: Instance, *, deployed: np.ndarray | None = None, transform: int = 0) -> Encoded:
    """Features of ``instance``; ``transform`` picks one of the 8 :data:`DIHEDRAL` isometries
    of the positions (distances, hence the reward terms, are unchanged by it)."""
    why = supports(instance)
    if why:
        raise InputError("instance", why)
    n, m, k = instance.n, instance.m, instance.k
    s = float(max(instance.width, instance.height))
    value = float(instance.reward.max()) if instance.reward.max() > 0 else 1.0
    fleet = instance.capacity.max(axis=0)
    fleet = np.where(fleet > 0, fleet, 1.0)
    demand = np.zeros((n, K_MAX))
    demand[:, :k] = instance.demand / fleet
    capacity = np.ones((m, K_MAX))
    capacity[:, :k] = instance.capacity / fleet
    times = [
        instance.horizon or 0.0,
        float(instance.arrival_time.max(initial=0.0)),
        float(instance.release_time.max(initial=0.0)),
    ]
    t_scale = max(times) if max(times) > 0 else 1.0
    dscale = instance.distance_cost * s / value
    glob = np.array([np.log1p(dscale), float(instance.return_to_start)])
    tpos = _isometry(instance.task_pos / s, instance.width / s, instance.height / s, transform)
    rpos = _isometry(instance.robot_pos / s, instance.width / s, instance.height / s, transform)
    flag = np.zeros(m) if deployed is None else np.asarray(deployed, dtype=float)
    task = np.concatenate(
        [
            tpos,
            demand,
            (instance.reward / value)[:, None],
            (instance.release_time / t_scale)[:, None],
            np.tile(glob, (n, 1)),
        ],
        axis=1,
    )
    robot = np.concatenate(
        [
            rpos,
            capacity,
            (instance.activation_cost / value)[:, None],
            (instance.arrival_time / t_scale)[:, None],
            flag[:, None],
            np.tile(glob, (m, 1)),
        ],
        axis=1,
    )
    c = instance.distance_cost / value
    f32 = lambda a: np.ascontiguousarray(a, dtype=np.float32)  # noqa: E731
    return Encoded(
        task=f32(task),
        robot=f32(robot),
        demand=f32(demand),
        capacity=f32(capacity),
        reward=f32(instance.reward / value),
        activation=f32(instance.activation_cost / value),
        leg_rt=f32(instance.robot_task_dist * c),
        leg_tt=f32(instance.task_task_dist * c),
        len_rt=f32(instance.robot_task_dist / s),
        len_tt=f32(instance.task_task_dist / s),
        closed=bool(instance.return_to_start),
        value_scale=value,
    )


def _isometry(p: np.ndarray, w: float, h: float, transform: int) -> np.ndarray:
    swap, fx, fy = DIHEDRAL[transform % len(DIHEDRAL)]
    x, y = p[:, 0].copy(), p[:, 1].copy()
    if fx:
        x = w - x
    if fy:
        y = h - y
    if swap:
        x, y = y, x
    return np.stack([x, y], axis=1)
