"""A plan and its scores in the ``mrta-solution/1`` JSON form.

The required fields are those of FORMATS.md; ``seed``, ``feasible``, ``gap`` and ``trace``
are optional extensions that outside tools may ignore.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from mrta_opt import fields
from mrta_opt.errors import InputError
from mrta_opt.evaluator import Evaluation
from mrta_opt.io import finite_or_none, read_json, write_json
from mrta_opt.tolerances import gap

FORMAT = "mrta-solution/1"
#: The fields FORMATS.md defines (``gap`` is written when there is a bound, and is derived from
#: it on reading); any other key (bar ``x-``/``x_`` extensions) is an error.
FIELDS = (
    "format",
    "instance",
    "solver",
    "routes",
    "objective",
    "reward",
    "activation_cost",
    "distance_cost",
    "runtime_s",
    "optimal",
    "bound",
    "feasible",
    "seed",
    "gap",
    "trace",
)


@dataclass(frozen=True)
class Solution:
    instance: str
    solver: str
    routes: Mapping[str, tuple[str, ...]]
    objective: float
    reward: float
    activation_cost: float
    distance_cost: float
    runtime_s: float
    optimal: bool = False
    bound: float | None = None
    feasible: bool | None = None
    seed: int | None = None
    trace: tuple[tuple[float, float], ...] = field(default=())

    @property
    def gap(self) -> float | None:
        """Gap to the solver's own proven bound (:func:`mrta_opt.tolerances.gap`), when it gave one."""
        if self.bound is None or not math.isfinite(self.bound):
            return None
        return gap(self.bound, self.objective)

    @classmethod
    def from_evaluation(
        cls,
        *,
        instance: str,
        solver: str,
        routes: Mapping[str, Sequence[str]],
        evaluation: Evaluation,
        runtime_s: float,
        optimal: bool = False,
        bound: float | None = None,
        seed: int | None = None,
        trace: Sequence[tuple[float, float]] = (),
    ) -> Solution:
        return cls(
            instance=instance,
            solver=solver,
            routes={r: tuple(ts) for r, ts in routes.items()},
            objective=evaluation.objective,
            reward=evaluation.reward,
            activation_cost=evaluation.activation_cost,
            distance_cost=evaluation.distance_cost,
            runtime_s=float(runtime_s),
            optimal=bool(optimal),
            bound=finite_or_none(bound),
            feasible=evaluation.feasible,
            seed=seed,
            trace=tuple((float(t), float(v)) for t, v in trace),
        )

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "format": FORMAT,
            "instance": self.instance,
            "solver": self.solver,
            "routes": {r: list(ts) for r, ts in self.routes.items()},
            "objective": self.objective,
            "reward": self.reward,
            "activation_cost": self.activation_cost,
            "distance_cost": self.distance_cost,
            "runtime_s": self.runtime_s,
            "optimal": self.optimal,
            "bound": finite_or_none(self.bound),
        }
        if self.feasible is not None:
            d["feasible"] = self.feasible
        if self.seed is not None:
            d["seed"] = self.seed
        if self.gap is not None:
            d["gap"] = self.gap
        if self.trace:
            d["trace"] = [list(p) for p in self.trace]
        return d

    @classmethod
    def from_dict(cls, data: Any) -> Solution:
        data = fields.document(data, FORMAT)
        fields.known_keys(data, FIELDS, "")
        routes = data.get("routes")
        if not isinstance(routes, dict):
            raise InputError("routes", "expected an object mapping robot id to a list of task ids")
        parsed: dict[str, tuple[str, ...]] = {}
        for rid, ts in routes.items():
            fields.unicode_text(rid, f"routes.{ascii(rid)[1:-1]}")
            if not isinstance(ts, list) or not all(isinstance(t, str) for t in ts):
                raise InputError(f"routes.{rid}", "expected a list of task ids (strings)")
            for i, t in enumerate(ts):
                fields.unicode_text(t, f"routes.{rid}[{i}]")
            parsed[rid] = tuple(ts)

        def num(key: str, default: float | None = 0.0) -> float | None:
            v = data.get(key, default)
            return None if v is None else fields.number(v, key)

        seed = data.get("seed")
        seed = None if seed is None else fields.json_integer(seed, "seed", low=0)  # as FORMATS.md: >= 0
        trace = data.get("trace", [])
        if not isinstance(trace, list) or not all(
            isinstance(p, list) and len(p) == 2 and all(fields.is_number(x) for x in p) for p in trace
        ):
            raise InputError("trace", "expected a list of [seconds, objective] pairs of finite numbers")
        if data.get("gap") is not None:
            fields.number(data["gap"], "gap")  # derived from bound and objective; checked, not kept
        if not isinstance(data.get("optimal", False), bool):
            raise InputError("optimal", "expected true or false")
        if not isinstance(data.get("feasible"), (bool, type(None))):
            raise InputError("feasible", "expected true, false or null")
        for key in ("instance", "solver"):
            if not isinstance(data.get(key, ""), str):
                raise InputError(key, "expected a string")
            fields.unicode_text(data.get(key, ""), key)
        return cls(
            instance=data.get("instance", ""),
            solver=data.get("solver", ""),
            routes=parsed,
            objective=num("objective"),
            reward=num("reward"),
            activation_cost=num("activation_cost"),
            distance_cost=num("distance_cost"),
            runtime_s=num("runtime_s"),
            optimal=bool(data.get("optimal", False)),
            bound=num("bound", None),
            feasible=data.get("feasible"),
            seed=seed,
            trace=tuple((float(a), float(b)) for a, b in trace),
        )

    @classmethod
    def load(cls, path: str | os.PathLike) -> Solution:
        return cls.from_dict(read_json(path))

    def dump(self, path: str | os.PathLike) -> None:
        write_json(path, self.to_dict())
