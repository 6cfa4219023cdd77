"""The immutable problem instance (paper §3) and its ``mrta-instance/1`` JSON form.

An :class:`Instance` holds numpy arrays, validated once on creation; :meth:`Instance.replace`
gives a changed, re-validated copy. Robots and tasks are addressed by index internally
(``0..m-1``, ``0..n-1``) and by their string ids in files.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Mapping

import numpy as np

from mrta_opt.errors import InputError
from mrta_opt.fields import document as _document, json_integer as _json_integer, known_keys as _known_keys
from mrta_opt.fields import number as _number
from mrta_opt.fields import optional as _optional, require as _require, unicode_text as _unicode_text
from mrta_opt.io import finite_or_none, read_json, write_json
from mrta_opt.limits import check_size
from mrta_opt.distance import ROUNDINGS, legs

FORMAT = "mrta-instance/1"
#: The fields FORMATS.md defines, per object; any other key (bar ``x-``/``x_`` extensions) is an error.
FIELDS = (
    "format",
    "name",
    "resources",
    "map",
    "distance_cost",
    "distance_rounding",
    "return_to_start",
    "speed",
    "horizon",
    "max_active_robots",
    "robots",
    "tasks",
)
MAP_FIELDS = ("width", "height")
ROBOT_FIELDS = ("id", "position", "capacity", "activation_cost", "arrival_time")
TASK_FIELDS = ("id", "position", "demand", "reward", "release_time", "service_time")
#: Largest magnitude of any number in an instance (FORMATS.md, "Magnitudes"): money, map size
#: and positions, capacities and demands, times. Far beyond any real instance, and small enough
#: that everything derived from it (legs, route values, travel times) stays a finite float.
MAX_MAGNITUDE = 1e12
#: Smallest speed, so that travel time = leg / speed stays finite.
MIN_SPEED = 1e-12


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Instance:
    """A static (or dynamic-ready) ST-SR-TA instance.

    Shapes: ``robot_pos [m, 2]``, ``capacity [m, K]``, ``activation_cost [m]``,
    ``arrival_time [m]``, ``task_pos [n, 2]``, ``demand [n, K]``, ``reward [n]``,
    ``release_time [n]``, ``service_time [n]``.
    """

    name: str
    resources: tuple[str, ...]
    width: float
    height: float
    robot_ids: tuple[str, ...]
    robot_pos: np.ndarray
    capacity: np.ndarray
    activation_cost: np.ndarray
    task_ids: tuple[str, ...]
    task_pos: np.ndarray
    demand: np.ndarray
    reward: np.ndarray
    arrival_time: np.ndarray = field(default=None)  # type: ignore[assignment]
    release_time: np.ndarray = field(default=None)  # type: ignore[assignment]
    service_time: np.ndarray = field(default=None)  # type: ignore[assignment]
    distance_cost: float = 1.0
    distance_rounding: str = "none"
    return_to_start: bool = False
    speed: float = 1.0
    horizon: float | None = None
    max_active_robots: int | None = None

    def __post_init__(self) -> None:
        m, n = len(self.robot_ids), len(self.task_ids)
        k = len(self.resources)
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        set_("resources", tuple(self.resources))
        set_("robot_ids", tuple(self.robot_ids))
        set_("task_ids", tuple(self.task_ids))
        for name, default_len in (("arrival_time", m), ("release_time", n), ("service_time", n)):
            if getattr(self, name) is None:
                set_(name, np.zeros(default_len))
        shapes = {
            "robot_pos": (m, 2),
            "capacity": (m, k),
            "activation_cost": (m,),
            "arrival_time": (m,),
            "task_pos": (n, 2),
            "demand": (n, k),
            "reward": (n,),
            "release_time": (n,),
            "service_time": (n,),
        }
        for name, shape in shapes.items():
            given = np.shape(getattr(self, name))
            # Same rank but other shape (e.g. a transposed [K, m] capacity) is an error, not a
            # silent reshape; other ranks (flat lists) are reshaped when the size fits.
            fits = np.size(getattr(self, name)) == math.prod(shape) and (
                len(given) != len(shape) or tuple(given) == shape
            )
            arr = np.asarray(getattr(self, name), dtype=float).reshape(shape) if fits else None
            if arr is None:
                raise InputError(name, f"expected shape {shape}, got {np.shape(getattr(self, name))}")
            if not np.all(np.isfinite(arr)):
                raise InputError(name, "contains NaN or infinity")
            set_(name, _ro(arr))
        _validate_arrays(self)

    # ------------------------------------------------------------------ sizes
    @property
    def m(self) -> int:
        """Number of robots."""
        return len(self.robot_ids)

    @property
    def n(self) -> int:
        """Number of tasks."""
        return len(self.task_ids)

    @property
    def k(self) -> int:
        """Number of resource dimensions K."""
        return len(self.resources)

    @property
    def is_static(self) -> bool:
        """All robots and tasks present at t = 0 and no horizon/fleet limit."""
        return (
            not self.arrival_time.any()
            and not self.release_time.any()
            and self.horizon is None
            and self.max_active_robots is None
        )

    # -------------------------------------------------------------- distances
    @cached_property
    def robot_task_dist(self) -> np.ndarray:
        """``[m, n]`` leg length from robot start i to task j (also task j back to start i)."""
        return _ro(legs(self.robot_pos, self.task_pos, self.distance_rounding))

    @cached_property
    def task_task_dist(self) -> np.ndarray:
        """``[n, n]`` leg length between tasks."""
        return _ro(legs(self.task_pos, self.task_pos, self.distance_rounding))

    # ------------------------------------------------------------ conversions
    def replace(self, **changes: Any) -> Instance:
        """A copy with some fields changed, validated again."""
        return dataclasses.replace(self, **changes)

    def robot_index(self, robot_id: str) -> int:
        """Index of robot ``robot_id`` (KeyError if it has none)."""
        return self.robot_indices[robot_id]

    def task_index(self, task_id: str) -> int:
        """Index of task ``task_id`` (KeyError if it has none)."""
        return self.task_indices[task_id]

    @cached_property
    def robot_indices(self) -> Mapping[str, int]:
        """Robot id -> index (``rid in instance.robot_indices`` asks whether it is a robot)."""
        return {r: i for i, r in enumerate(self.robot_ids)}

    @cached_property
    def task_indices(self) -> Mapping[str, int]:
        """Task id -> index."""
        return {t: j for j, t in enumerate(self.task_ids)}

    def to_dict(self) -> dict[str, Any]:
        num = lambda x: int(x) if float(x).is_integer() and abs(x) < 2**53 else float(x)  # noqa: E731
        vec = lambda a: [num(x) for x in a]  # noqa: E731
        return {
            "format": FORMAT,
            "name": self.name,
            "resources": list(self.resources),
            "map": {"width": float(self.width), "height": float(self.height)},
            "distance_cost": float(self.distance_cost),
            "distance_rounding": self.distance_rounding,
            "return_to_start": bool(self.return_to_start),
            "speed": float(self.speed),
            "horizon": finite_or_none(self.horizon),
            "max_active_robots": self.max_active_robots,
            "robots": [
                {
                    "id": rid,
                    "position": vec(self.robot_pos[i]),
                    "capacity": vec(self.capacity[i]),
                    "activation_cost": float(self.activation_cost[i]),
                    "arrival_time": float(self.arrival_time[i]),
                }
                for i, rid in enumerate(self.robot_ids)
            ],
            "tasks": [
                {
                    "id": tid,
                    "position": vec(self.task_pos[j]),
                    "demand": vec(self.demand[j]),
                    "reward": float(self.reward[j]),
                    "release_time": float(self.release_time[j]),
                    "service_time": float(self.service_time[j]),
                }
                for j, tid in enumerate(self.task_ids)
            ],
        }

    @classmethod
    def from_dict(cls, data: Any) -> Instance:
        """Parse and validate ``mrta-instance/1``; raises :class:`InputError` naming the field."""
        return _parse(data)

    @classmethod
    def load(cls, path: str | os.PathLike) -> Instance:
        return _parse(read_json(path))

    def dump(self, path: str | os.PathLike) -> None:
        write_json(path, self.to_dict())


# ---------------------------------------------------------------- validation
def _validate_arrays(inst: Instance) -> None:
    if not isinstance(inst.name, str):
        raise InputError("name", "expected a string")
    _unicode_text(inst.name, "name")
    for i, r in enumerate(inst.resources):
        if not isinstance(r, str):
            raise InputError(f"resources[{i}]", "expected a string")
        _unicode_text(r, f"resources[{i}]")
    if len(set(inst.resources)) != len(inst.resources):
        raise InputError("resources", "duplicate resource names")
    for what, ids in (("robots", inst.robot_ids), ("tasks", inst.task_ids)):
        seen: dict[str, int] = {}
        for i, x in enumerate(ids):
            if not isinstance(x, str) or not x:
                raise InputError(f"{what}[{i}].id", "expected a non-empty string")
            _unicode_text(x, f"{what}[{i}].id")
            if x in seen:
                raise InputError(f"{what}[{i}].id", f"duplicate id {x!r} (also {what}[{seen[x]}])")
            seen[x] = i
    if not (math.isfinite(inst.width) and inst.width > 0):
        raise InputError("map.width", "expected a positive finite number")
    if not (math.isfinite(inst.height) and inst.height > 0):
        raise InputError("map.height", "expected a positive finite number")
    if not (math.isfinite(inst.distance_cost) and inst.distance_cost >= 0):
        raise InputError("distance_cost", "expected a finite number >= 0")
    if inst.distance_rounding not in ROUNDINGS:
        raise InputError("distance_rounding", f"expected one of {list(ROUNDINGS)}, got {inst.distance_rounding!r}")
    if not (math.isfinite(inst.speed) and inst.speed > 0):
        raise InputError("speed", "expected a positive finite number")
    if inst.horizon is not None and not (math.isfinite(inst.horizon) and inst.horizon >= 0):
        raise InputError("horizon", "expected null or a finite number >= 0")
    if inst.max_active_robots is not None and (
        isinstance(inst.max_active_robots, bool)
        or not isinstance(inst.max_active_robots, int)
        or inst.max_active_robots < 1
    ):
        raise InputError("max_active_robots", "expected null or an integer >= 1")
    checks = (
        ("robots", "capacity", inst.capacity),
        ("robots", "activation_cost", inst.activation_cost),
        ("robots", "arrival_time", inst.arrival_time),
        ("tasks", "demand", inst.demand),
        ("tasks", "reward", inst.reward),
        ("tasks", "release_time", inst.release_time),
        ("tasks", "service_time", inst.service_time),
    )
    for what, name, arr in checks:
        bad = np.argwhere(arr < 0)
        if len(bad):
            i = int(bad[0][0])
            value = float(arr.flat[np.ravel_multi_index(tuple(bad[0]), arr.shape)])
            raise InputError(f"{what}[{i}].{name}", f"negative value {value}")
    for what, pos in (("robots", inst.robot_pos), ("tasks", inst.task_pos)):
        off = np.flatnonzero((pos[:, 0] < 0) | (pos[:, 0] > inst.width) | (pos[:, 1] < 0) | (pos[:, 1] > inst.height))
        if len(off):
            i = int(off[0])
            raise InputError(
                f"{what}[{i}].position", f"{pos[i].tolist()} is off the map [0, {inst.width}] x [0, {inst.height}]"
            )
    _check_magnitudes(inst)


def _check_magnitudes(inst: Instance) -> None:
    """Every number within :data:`MAX_MAGNITUDE` (and the speed at least :data:`MIN_SPEED`):
    finite values such as a reward of 1e308 would overflow later, in sums or integer scaling."""
    limit = f"beyond the limit of {MAX_MAGNITUDE:g} on magnitudes (FORMATS.md)"
    for name, value in (
        ("map.width", inst.width),
        ("map.height", inst.height),
        ("distance_cost", inst.distance_cost),
        ("speed", inst.speed),
        ("horizon", inst.horizon),
    ):
        if value is not None and abs(value) > MAX_MAGNITUDE:
            raise InputError(name, f"{value:g} is {limit}")
    if inst.speed < MIN_SPEED:
        raise InputError("speed", f"{inst.speed:g} is below the smallest speed {MIN_SPEED:g} (FORMATS.md)")
    arrays = (
        ("robots", "position", inst.robot_pos),
        ("robots", "capacity", inst.capacity),
        ("robots", "activation_cost", inst.activation_cost),
        ("robots", "arrival_time", inst.arrival_time),
        ("tasks", "position", inst.task_pos),
        ("tasks", "demand", inst.demand),
        ("tasks", "reward", inst.reward),
        ("tasks", "release_time", inst.release_time),
        ("tasks", "service_time", inst.service_time),
    )
    for what, name, arr in arrays:
        big = np.argwhere(np.abs(arr) > MAX_MAGNITUDE)
        if len(big):
            at = tuple(int(x) for x in big[0])
            inner = f"[{at[1]}]" if len(at) > 1 else ""
            raise InputError(f"{what}[{at[0]}].{name}{inner}", f"{float(arr[at]):g} is {limit}")


def _vector(x: Any, where: str, length: int, *, nonneg: bool) -> list[float]:
    if not isinstance(x, list):
        raise InputError(where, f"expected a list of {length} numbers, got {type(x).__name__}")
    if len(x) != length:
        raise InputError(where, f"expected {length} values, got {len(x)}")
    return [_number(v, f"{where}[{i}]", nonneg=nonneg) for i, v in enumerate(x)]


def _id(item: Mapping, where: str) -> str:
    x = _require(item, "id", where)
    if not isinstance(x, str) or not x:
        raise InputError(f"{where}id", "expected a non-empty string")
    return x


def _parse(data: Any) -> Instance:
    data = _document(data, FORMAT)
    _known_keys(data, FIELDS, "")
    name = _optional(data, "name", "")
    if not isinstance(name, str):
        raise InputError("name", "expected a string")
    resources = _require(data, "resources", "")
    if not isinstance(resources, list) or not all(isinstance(r, str) for r in resources):
        raise InputError("resources", "expected a list of resource names (strings)")
    k = len(resources)
    mp = _require(data, "map", "")
    if not isinstance(mp, dict):
        raise InputError("map", "expected an object with width and height")
    _known_keys(mp, MAP_FIELDS, "map.")
    width = _number(_require(mp, "width", "map."), "map.width", positive=True)
    height = _number(_require(mp, "height", "map."), "map.height", positive=True)
    rounding = _optional(data, "distance_rounding", "none")
    if rounding not in ROUNDINGS:
        raise InputError("distance_rounding", f"expected one of {list(ROUNDINGS)}, got {rounding!r}")
    rts = _optional(data, "return_to_start", False)
    if not isinstance(rts, bool):
        raise InputError("return_to_start", "expected true or false")
    horizon = data.get("horizon")
    horizon = None if horizon is None else _number(horizon, "horizon", nonneg=True)
    mar = data.get("max_active_robots")
    if mar is not None:
        try:
            mar = _json_integer(mar, "max_active_robots", low=1)
        except InputError:
            raise InputError("max_active_robots", f"expected null or an integer >= 1, got {mar!r}"[:200]) from None

    def rows(key: str) -> list[dict]:
        items = _require(data, key, "")
        if not isinstance(items, list):
            raise InputError(key, "expected a list")
        for i, it in enumerate(items):
            if not isinstance(it, dict):
                raise InputError(f"{key}[{i}]", "expected an object")
            _known_keys(it, ROBOT_FIELDS if key == "robots" else TASK_FIELDS, f"{key}[{i}].")
        return items

    count = lambda key: len(data[key]) if isinstance(data.get(key), list) else 0  # noqa: E731
    check_size(count("tasks"), count("robots"), k)  # before any per-item work (mrta_opt/limits.py)
    robots = rows("robots")
    tasks = rows("tasks")
    r_ids, r_pos, cap, act, arr = [], [], [], [], []
    for i, r in enumerate(robots):
        w = f"robots[{i}]."
        r_ids.append(_id(r, w))
        r_pos.append(_vector(_require(r, "position", w), f"{w}position", 2, nonneg=False))
        cap.append(_vector(_require(r, "capacity", w), f"{w}capacity", k, nonneg=True))
        act.append(_number(_optional(r, "activation_cost", 0.0), f"{w}activation_cost", nonneg=True))
        arr.append(_number(_optional(r, "arrival_time", 0.0), f"{w}arrival_time", nonneg=True))
    t_ids, t_pos, dem, rew, rel, svc = [], [], [], [], [], []
    for j, t in enumerate(tasks):
        w = f"tasks[{j}]."
        t_ids.append(_id(t, w))
        t_pos.append(_vector(_require(t, "position", w), f"{w}position", 2, nonneg=False))
        dem.append(_vector(_require(t, "demand", w), f"{w}demand", k, nonneg=True))
        rew.append(_number(_require(t, "reward", w), f"{w}reward", nonneg=True))
        rel.append(_number(_optional(t, "release_time", 0.0), f"{w}release_time", nonneg=True))
        svc.append(_number(_optional(t, "service_time", 0.0), f"{w}service_time", nonneg=True))
    m, n = len(r_ids), len(t_ids)
    return Instance(
        name=name,
        resources=tuple(resources),
        width=width,
        height=height,
        robot_ids=tuple(r_ids),
        robot_pos=np.array(r_pos, dtype=float).reshape(m, 2),
        capacity=np.array(cap, dtype=float).reshape(m, k),
        activation_cost=np.array(act, dtype=float),
        arrival_time=np.array(arr, dtype=float),
        task_ids=tuple(t_ids),
        task_pos=np.array(t_pos, dtype=float).reshape(n, 2),
        demand=np.array(dem, dtype=float).reshape(n, k),
        reward=np.array(rew, dtype=float),
        release_time=np.array(rel, dtype=float),
        service_time=np.array(svc, dtype=float),
        distance_cost=_number(_optional(data, "distance_cost", 1.0), "distance_cost", nonneg=True),
        distance_rounding=rounding,
        return_to_start=rts,
        speed=_number(_optional(data, "speed", 1.0), "speed", positive=True),
        horizon=horizon,
        max_active_robots=mar,
    )
