"""Build an allocation instance from a CVRPLIB file without the project importer (tests only).

K = 1, k identical robots at the depot, closed routes, TSPLIB nint distances, no activation
cost, and a reward per customer large enough that serving everyone is optimal; then the
optimal plan's distance is the published CVRP optimum.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import vrplib

from mrta_opt.instance import Instance


def cvrp_instance(path: Path) -> tuple[Instance, int]:
    """(instance, published optimal cost) for a CVRPLIB ``.vrp`` with its ``.sol`` next to it."""
    data = vrplib.read_instance(str(path))
    k = int(re.search(r"-k(\d+)", path.stem).group(1))
    coords = np.asarray(data["node_coord"], dtype=float)
    demand = np.asarray(data["demand"], dtype=float)
    depot = int(np.asarray(data["depot"]).ravel()[0])
    customers = [j for j in range(len(coords)) if j != depot]
    lo = coords.min(0)
    pos = coords - lo  # map = bounding box, shifted to the origin (distances unchanged)
    width, height = np.maximum(pos.max(0), 1.0)
    legs = np.floor(np.sqrt(((pos[:, None] - pos[None]) ** 2).sum(-1)) + 0.5)
    reward = 10.0 * 2 * legs.max()
    inst = Instance(
        name=path.stem,
        resources=("load",),
        width=float(width),
        height=float(height),
        robot_ids=tuple(f"V{i}" for i in range(k)),
        robot_pos=np.repeat(pos[[depot]], k, axis=0),
        capacity=np.full((k, 1), float(data["capacity"])),
        activation_cost=np.zeros(k),
        task_ids=tuple(f"C{j}" for j in customers),
        task_pos=pos[customers],
        demand=demand[customers, None],
        reward=np.full(len(customers), reward),
        distance_rounding="nint",
        return_to_start=True,
    )
    cost = int(vrplib.read_solution(str(path.with_suffix(".sol")))["cost"])
    return inst, cost
