"""Normalised robot and task features for the two allocation layers.

The Global Allocation layer matches on *attributes* (paper §4.1; PAPER-NOTES: §5.3 (5) says
the two-stage baseline differs by folding coordinates in), so positions are left out unless
``use_position`` is set; space is the Sequence layer's business.

- robot: remaining resources / fleet max capacity per resource ``[K]``, activation cost still
  to pay / value scale ``[1]`` (0 once deployed: it is sunk), deployed flag ``[1]``
  (+ position / map size ``[2]``): ``robot_dim(K) = K + 2 (+2)``.
- task: demand / fleet max capacity ``[K]``, reward / value scale ``[1]`` (+ position / map
  size ``[2]``): ``task_dim(K) = K + 1 (+2)``.

Demands and remaining resources share one scale, so "fits" is ``task[:K] <= robot[:K]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrta_opt.instance import Instance


@dataclass(frozen=True)
class Scale:
    """Normalisers: ``capacity [K]`` (max per resource over the fleet), ``value`` (max task
    reward, or max activation cost if larger), ``size`` (map extent)."""

    capacity: np.ndarray
    value: float
    size: float

    @classmethod
    def of(
        cls, capacity: np.ndarray, reward: np.ndarray, activation_cost: np.ndarray, width: float, height: float
    ) -> Scale:
        cap = np.asarray(capacity, dtype=float).reshape(-1, np.shape(capacity)[-1]).max(0, initial=0.0)
        value = max(float(np.max(reward, initial=0.0)), float(np.max(activation_cost, initial=0.0)))
        return cls(
            capacity=np.where(cap > 0, cap, 1.0), value=value if value > 0 else 1.0, size=float(max(width, height))
        )

    @classmethod
    def of_instance(cls, inst: Instance) -> Scale:
        return cls.of(inst.capacity, inst.reward, inst.activation_cost, inst.width, inst.height)


def robot_dim(k: int, use_position: bool) -> int:
    return k + 2 + (2 if use_position else 0)


def task_dim(k: int, use_position: bool) -> int:
    return k + 1 + (2 if use_position else 0)


def robot_features(
    remaining: np.ndarray,
    activation_cost: np.ndarray,
    deployed: np.ndarray,
    position: np.ndarray,
    scale: Scale,
    use_position: bool,
) -> np.ndarray:
    """``remaining [m, K]``, ``activation_cost [m]``, ``deployed [m]``, ``position [m, 2]``
    -> ``[m, robot_dim]`` float32."""
    dep = np.asarray(deployed, dtype=float).reshape(-1, 1)
    parts = [
        np.asarray(remaining, dtype=float) / scale.capacity,
        np.asarray(activation_cost, dtype=float).reshape(-1, 1) / scale.value * (1.0 - dep),
        dep,
    ]
    if use_position:
        parts.append(np.asarray(position, dtype=float) / scale.size)
    return np.concatenate(parts, axis=1).astype(np.float32)


def task_features(
    demand: np.ndarray, reward: np.ndarray, position: np.ndarray, scale: Scale, use_position: bool
) -> np.ndarray:
    """``demand [n, K]``, ``reward [n]``, ``position [n, 2]`` -> ``[n, task_dim]`` float32."""
    parts = [
        np.asarray(demand, dtype=float) / scale.capacity,
        np.asarray(reward, dtype=float).reshape(-1, 1) / scale.value,
    ]
    if use_position:
        parts.append(np.asarray(position, dtype=float) / scale.size)
    return np.concatenate(parts, axis=1).astype(np.float32)


def instance_features(inst: Instance, use_position: bool) -> tuple[np.ndarray, np.ndarray, Scale]:
    """Features of a static instance at t = 0 (every robot allocable, none deployed)."""
    scale = Scale.of_instance(inst)
    robots = robot_features(inst.capacity, inst.activation_cost, np.zeros(inst.m), inst.robot_pos, scale, use_position)
    tasks = task_features(inst.demand, inst.reward, inst.task_pos, scale, use_position)
    return robots, tasks, scale
