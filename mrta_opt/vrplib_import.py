"""Import CVRP instances in VRPLIB format (read with the ``vrplib`` package) as allocation
instances, and read their ``.sol`` files.

A CVRP instance is the K = 1 special case of the allocation problem (DESIGN.md): ``k`` robots
at the depot, each with the instance's ``CAPACITY`` (resource ``"load"``), closed routes
(``return_to_start``), zero activation cost, ``distance_rounding = "nint"`` (TSPLIB EUC_2D),
speed 1. ``k`` is the number after ``-k`` in the name, else the ``No of trucks`` count in the
COMMENT. Task ``T{j}`` is the j-th customer in file order, i.e. VRPLIB node ``j + 2`` and
``.sol`` customer number ``j + 1``.

Every task gets the same reward ``R = B + 1`` where ``B`` bounds the length of *any* plan:
each served task is entered by exactly one leg, of length at most its largest distance to any
other node, and each of the at most ``k`` routes has one return leg, of length at most the
largest depot distance. So ``B = sum_j max_a d(a, j) + k * max_j d(0, j)`` (integer, since
legs are nint-rounded). A plan serving all n tasks is worth at least ``n R - B > (n - 1) R``,
more than any plan that leaves a task out; CVRPLIB instances are feasible with k vehicles, so
the optimum serves every task and its distance is the CVRP optimum: objective = ``n R - cost``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from mrta_opt.errors import InputError
from mrta_opt.instance import MAX_MAGNITUDE, Instance
from mrta_opt.limits import check_size


def _read(path: Path, what: str) -> Any:
    import vrplib  # a core dependency; imported here so `import mrta_opt` stays light

    if not path.is_file():
        raise InputError(str(path), "no such file")
    from mrta_opt.limits import ENV_MAX_INPUT_BYTES, max_input_bytes, size_text

    cap = max_input_bytes()
    if path.stat().st_size > cap:
        raise InputError(
            str(path), f"larger than the input limit of {size_text(cap)} (set {ENV_MAX_INPUT_BYTES} to raise it)"
        )
    try:
        return (
            vrplib.read_instance(path, compute_edge_weights=False) if what == "instance" else vrplib.read_solution(path)
        )
    except (RuntimeError, ValueError, IndexError, KeyError, TypeError) as exc:
        raise InputError(str(path), f"not a readable VRPLIB {what} ({exc})") from None


def _dimension(data: dict, p: Path) -> int:
    """DIMENSION, the number of nodes (depot included) every node section must list."""
    if "dimension" not in data:
        raise InputError("DIMENSION", f"missing in {p.name}")
    try:
        dim = int(data["dimension"])
    except (TypeError, ValueError):
        dim = 0
    if dim < 1 or str(data["dimension"]).strip() != str(dim):
        raise InputError("DIMENSION", f"{p.name}: expected a positive integer, got {data['dimension']!r}"[:200])
    return dim


def _check_magnitudes(coords: np.ndarray, demand: np.ndarray, capacity: float) -> None:
    """Every number within the instance format's limit, checked here so the error names the
    VRPLIB section (a coordinate of 1e300 would otherwise overflow the legs into an infinite reward)."""
    limit = f"beyond the limit of {MAX_MAGNITUDE:g} on magnitudes (FORMATS.md)"
    for section, arr in (("NODE_COORD_SECTION", coords), ("DEMAND_SECTION", demand)):
        bad = np.flatnonzero(~np.isfinite(arr).all(-1) if arr.ndim > 1 else ~np.isfinite(arr))
        if len(bad):
            raise InputError(section, f"node {int(bad[0]) + 1}: NaN or infinity is not allowed")
        big = np.flatnonzero((np.abs(arr) > MAX_MAGNITUDE).any(-1) if arr.ndim > 1 else np.abs(arr) > MAX_MAGNITUDE)
        if len(big):
            raise InputError(section, f"node {int(big[0]) + 1}: {np.abs(arr[big[0]]).max():g} is {limit}")
    if not (np.isfinite(capacity) and abs(capacity) <= MAX_MAGNITUDE):
        raise InputError("CAPACITY", f"{capacity:g} is {limit}")


def _vehicles(name: str, data: dict) -> int:
    match = re.search(r"-k(\d+)", name)
    if match is None:
        match = re.search(r"no of trucks:\s*(\d+)", str(data.get("comment", "")), re.IGNORECASE)
    if match is None and "vehicles" in data:
        return int(data["vehicles"])
    if match is None:
        raise InputError(
            "name",
            f"cannot tell the number of vehicles of {name!r} (no -k<N> in the "
            "name, no 'No of trucks' in COMMENT, no VEHICLES field)",
        )
    k = int(match.group(1))
    if k < 1:
        raise InputError("name", f"{name!r} has {k} vehicles")
    return k


def reward_bound(dist: np.ndarray, depot: int, k: int) -> float:
    """``B`` of the module docstring for a full ``[N, N]`` leg matrix (depot row included)."""
    customers = np.array([i for i in range(len(dist)) if i != depot], dtype=np.intp)
    if len(customers) == 0:
        return 0.0
    entering = dist[:, customers].max(0).sum()
    return float(entering + k * dist[depot, customers].max())


def import_vrplib(path: str | os.PathLike, *, name: str | None = None) -> Instance:
    """Read a CVRP ``.vrp`` file into an :class:`Instance` (see the module docstring)."""
    p = Path(path)
    data = _read(p, "instance")
    name = name or str(data.get("name") or p.stem)
    ewt = str(data.get("edge_weight_type", "")).strip()
    if ewt != "EUC_2D":
        raise InputError("EDGE_WEIGHT_TYPE", f"only EUC_2D is supported, got {ewt or 'none'!r}")
    for key in ("node_coord", "demand", "capacity", "depot"):
        if key not in data:
            raise InputError(key.upper(), f"missing in {p.name}")
    depots = np.atleast_1d(np.asarray(data["depot"], dtype=int))
    if len(depots) != 1:
        raise InputError("DEPOT_SECTION", f"expected exactly one depot, got {len(depots)}")
    depot = int(depots[0])
    coords = np.asarray(data["node_coord"], dtype=float)
    demand = np.asarray(data["demand"], dtype=float)
    capacity = float(np.asarray(data["capacity"]).reshape(-1)[0])
    dim = _dimension(data, p)
    # a truncated file (a section cut short) must not import as a smaller instance
    for section, rows in (("NODE_COORD_SECTION", len(coords)), ("DEMAND_SECTION", len(demand))):
        if rows != dim:
            raise InputError(
                "DIMENSION",
                f"{p.name}: DIMENSION is {dim} but {section} has {rows} nodes (a truncated or inconsistent file)",
            )
    if coords.ndim != 2 or coords.shape[1] != 2 or len(demand) != len(coords):
        raise InputError("NODE_COORD_SECTION", f"expected {len(demand)} 2-D coordinates, got shape {coords.shape}")
    if not 0 <= depot < dim:
        raise InputError("DEPOT_SECTION", f"depot node {depot + 1} is not one of the {dim} nodes")
    _check_magnitudes(coords, demand, capacity)
    # Positions must lie on the [0, W] x [0, H] map: shift by the minimum only if it is
    # negative (distances are unchanged by a shift, so optima are too).
    coords = coords - np.minimum(coords.min(0), 0.0)
    k = _vehicles(name, data)
    check_size(len(coords) - 1, k, 1)  # before the N x N leg matrix
    customers = [i for i in range(len(coords)) if i != depot]
    d = np.floor(np.sqrt(((coords[:, None] - coords[None]) ** 2).sum(-1)) + 0.5)
    reward = reward_bound(d, depot, k) + 1.0
    if reward > MAX_MAGNITUDE:  # name the cause, not the derived field (tasks[0].reward)
        raise InputError(
            "NODE_COORD_SECTION",
            f"{p.name}: the coordinates span too far: the full-service "
            f"reward R = {reward:g} (module docstring) is beyond the limit of {MAX_MAGNITUDE:g} "
            "on magnitudes (FORMATS.md)",
        )
    n = len(customers)
    return Instance(
        name=name,
        resources=("load",),
        width=max(float(coords[:, 0].max()), 1.0),
        height=max(float(coords[:, 1].max()), 1.0),
        robot_ids=tuple(f"A{i}" for i in range(k)),
        robot_pos=np.repeat(coords[[depot]], k, axis=0),
        capacity=np.full((k, 1), capacity),
        activation_cost=np.zeros(k),
        task_ids=tuple(f"T{j}" for j in range(n)),
        task_pos=coords[customers],
        demand=demand[customers].reshape(n, 1),
        reward=np.full(n, reward),
        distance_rounding="nint",
        return_to_start=True,
        speed=1.0,
    )


def read_vrplib_solution(path: str | os.PathLike) -> tuple[list[list[int]], float]:
    """Routes of a CVRPLIB ``.sol`` file as 0-based task indices (customer ``c`` -> task
    ``c - 1``, the depot being node 0), and its ``Cost``."""
    p = Path(path)
    data = _read(p, "solution")
    routes = data.get("routes")
    if not routes:
        raise InputError(str(p), "no 'Route #' lines")
    if "cost" not in data:
        raise InputError(str(p), "no 'Cost' line")
    out = []
    for r, route in enumerate(routes):
        idx = [int(c) - 1 for c in route]
        if any(j < 0 for j in idx):
            raise InputError(f"{p.name}: Route #{r + 1}", "customer numbers start at 1")
        out.append(idx)
    return out, float(data["cost"])


def solution_plan(instance: Instance, routes: list[list[int]]) -> dict[str, list[str]]:
    """``.sol`` routes as an id plan for :func:`mrta_opt.evaluator.evaluate` (route r -> robot r)."""
    if len(routes) > instance.m:
        raise InputError("routes", f"{len(routes)} routes but only {instance.m} robots")
    for r, route in enumerate(routes):
        for j in route:
            if not 0 <= j < instance.n:
                raise InputError(f"routes[{r}]", f"customer {j + 1} is not in {instance.name} ({instance.n} customers)")
    return {instance.robot_ids[r]: [instance.task_ids[j] for j in route] for r, route in enumerate(routes)}


def _check_file_name(name: str, out: Path, source: str | os.PathLike) -> None:
    """``{name}.json`` must be a plain file name inside ``out``: the NAME of a ``.vrp`` file
    is its author's text, and ``../../x`` or ``/etc/x`` would write outside the folder."""
    bad = None
    if not name:
        bad = "is empty"
    elif "\0" in name or any(not ch.isprintable() for ch in name):
        bad = "holds a NUL or control character"
    elif "/" in name or "\\" in name or os.sep in name or (os.altsep and os.altsep in name):
        bad = "holds a path separator"
    elif ".." in name:
        bad = "holds '..'"
    elif os.path.isabs(name) or name.startswith("."):
        bad = "is an absolute or hidden name"
    if bad is None:
        base = out.resolve()
        target = (base / f"{name}.json").resolve()
        if target.parent != base:
            bad = "resolves outside the output folder"
    if bad is not None:
        raise InputError(
            "NAME",
            f"{source}: instance name {name!r} {bad}; it names the output file, so it must be a plain file name"[:300],
        )


def import_set(paths: list[str | os.PathLike], out_dir: str | os.PathLike) -> dict[str, Any]:
    """Import several ``.vrp`` files into ``out_dir`` with ``manifest.json``; where a ``.sol``
    lies next to a file, ``best_known.json`` gets its objective and distance as scored by the
    evaluator, after checking that distance against the file's ``Cost``."""
    import hashlib

    from mrta_opt.evaluator import evaluate
    from mrta_opt.io import dumps, write_atomic, write_json

    out = Path(out_dir)
    texts, best, entries = {}, {}, []
    for path in paths:  # everything is read and checked before anything is written
        inst = import_vrplib(path)
        _check_file_name(inst.name, out, path)
        if f"{inst.name}.json" in texts:  # one output file per name: a second would overwrite the first
            raise InputError(str(path), f"instance name {inst.name!r} repeats an earlier file's")
        sol = Path(path).with_suffix(".sol")
        if sol.is_file():
            routes, cost = read_vrplib_solution(sol)
            ev = evaluate(inst, solution_plan(inst, routes))
            if not ev.feasible or ev.tasks_served != inst.n or abs(ev.distance - cost) > 1e-9:
                raise InputError(
                    str(sol),
                    f"published routes do not check out (feasible={ev.feasible}, "
                    f"served {ev.tasks_served}/{inst.n}, distance {ev.distance:g} vs Cost {cost:g})",
                )
            best[inst.name] = {
                "objective": ev.objective,
                "source": "CVRPLIB published optimum",
                "distance": ev.distance,
            }
        text = dumps(inst.to_dict())
        texts[f"{inst.name}.json"] = text
        entries.append(
            {
                "file": f"{inst.name}.json",
                "sha256": hashlib.sha256(text.encode()).hexdigest(),
                "name": inst.name,
                "source": Path(path).name,
                "n": inst.n,
                "m": inst.m,
                "k": inst.k,
            }
        )
    manifest = {
        "format": "mrta-manifest/1",
        "family": "cvrplib",
        "parameters": [{"source": "VRPLIB import (mrta_opt.vrplib_import)", "files": [e["source"] for e in entries]}],
        "instances": entries,
    }
    created = [out / f for f in [*texts, "best_known.json", "manifest.json"] if not (out / f).exists()]
    try:
        for file, text in texts.items():
            write_atomic(out / file, text)
        if best:
            write_json(out / "best_known.json", best)
        write_json(out / "manifest.json", manifest)
    except BaseException:  # disk full half-way: remove what this call added, so no set lacks its manifest
        for f in created:
            try:
                f.unlink()
            except OSError:
                pass
        raise
    return manifest
