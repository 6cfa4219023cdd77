"""Shared fixtures: small random instances built without the generator (so solver tests do
not depend on generator families), and a path to the committed CVRPLIB sources
(``instances/cvrplib/vrplib``: the tests read nothing outside the repository)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mrta_opt.instance import Instance

ROOT = Path(__file__).resolve().parents[1]
CVRPLIB = ROOT / "instances" / "cvrplib" / "vrplib"


def random_instance(
    n: int,
    m: int,
    k: int = 3,
    seed: int = 0,
    *,
    return_to_start: bool = False,
    identical_robots: bool = False,
    size: float = 20.0,
) -> Instance:
    """A random static instance: most but not all tasks worth serving."""
    rng = np.random.default_rng(seed)
    cap = rng.integers(3, 11, size=(m, k)).astype(float)
    pos = rng.uniform(0, size, size=(m, 2))
    act = rng.uniform(2, 8, size=m).round(2)
    if identical_robots:
        cap[:] = cap[0]
        pos[:] = pos[0]
        act[:] = act[0]
    return Instance(
        name=f"rand-n{n}-m{m}-k{k}-s{seed}",
        resources=tuple(f"r{x}" for x in range(k)),
        width=size,
        height=size,
        robot_ids=tuple(f"A{i}" for i in range(m)),
        robot_pos=pos,
        capacity=cap,
        activation_cost=act,
        task_ids=tuple(f"T{j}" for j in range(n)),
        task_pos=rng.uniform(0, size, size=(n, 2)),
        demand=rng.integers(0, 4, size=(n, k)).astype(float),
        reward=rng.uniform(3, 15, size=n).round(2),
        return_to_start=return_to_start,
    )


@pytest.fixture
def make_instance():
    return random_instance


@pytest.fixture
def cvrplib_dir() -> Path:
    return CVRPLIB
