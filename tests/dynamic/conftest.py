"""Tiny hand-checkable dynamic scenarios for the simulator tests."""

from __future__ import annotations

import numpy as np
import pytest

from mrta_opt.instance import Instance


def scenario(robots, tasks, *, k: int = 1, size: float = 20.0, **kw) -> Instance:
    """``robots``: (x, y, capacity list, activation, arrival); ``tasks``: (x, y, demand list, reward, release[, service])."""
    return Instance(
        name="tiny",
        resources=tuple(f"r{i}" for i in range(k)),
        width=size,
        height=size,
        robot_ids=tuple(f"A{i}" for i in range(len(robots))),
        robot_pos=np.array([[r[0], r[1]] for r in robots], float).reshape(-1, 2),
        capacity=np.array([r[2] for r in robots], float).reshape(-1, k),
        activation_cost=np.array([r[3] for r in robots], float),
        arrival_time=np.array([r[4] for r in robots], float),
        task_ids=tuple(f"T{j}" for j in range(len(tasks))),
        task_pos=np.array([[t[0], t[1]] for t in tasks], float).reshape(-1, 2),
        demand=np.array([t[2] for t in tasks], float).reshape(-1, k),
        reward=np.array([t[3] for t in tasks], float),
        release_time=np.array([t[4] for t in tasks], float),
        service_time=np.array([t[5] if len(t) > 5 else 0.0 for t in tasks], float),
        **kw,
    )


@pytest.fixture
def make_scenario():
    return scenario
