"""The run record: one row of the results store, frozen, on its way store → gaps → latency →
report.

Its fields are the ``runs`` columns (reports/README.md), then what the report adds: ``gap``,
``ref_kind`` and ``ref_value`` (:func:`mrta_opt.bench.gaps.with_gaps`), ``dgap`` (the distance
gap on CVRPLIB sets) and ``label``, the variant label within a set
(:func:`mrta_opt.bench.labels.variant_labels`); ``solver`` always stays the registered name. A
record is never changed in place (:meth:`RunRecord.with_` gives a changed copy); it reads by
attribute (``run.solver``) or, like the dict rows it replaced, by key (``run["solver"]``,
``run.get("gap")``, ``{**run}``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from typing import Any


@dataclasses.dataclass(frozen=True)
class RunRecord(Mapping[str, Any]):
    # -- the store's columns
    id: int | None = None
    kind: str = "static"
    instance_sha256: str = ""
    instance_name: str = ""
    instance_set: str = ""
    n: int = 0
    m: int = 0
    k: int = 0
    solver: str = ""
    params: dict[str, Any] | None = None
    seed: int = 0
    time_limit: float = 0.0
    status: str = "ok"
    objective: float | None = None
    reward: float | None = None
    activation_cost: float | None = None
    distance_cost: float | None = None
    feasible: bool | None = None
    optimal: bool | None = None
    bound: float | None = None
    runtime: float | None = None
    trace: list[Any] | None = None
    routes: list[Any] | None = None
    metrics: dict[str, Any] | None = None
    versions: dict[str, Any] | None = None
    error: str | None = None
    integrity: str | None = None
    host: str | None = None
    created_at: str | None = None
    # -- provenance (schema 2; None in rows stored before it: unknown)
    code_commit: str | None = None
    code_dirty: bool | None = None
    code_tree: str | None = None
    code_version: str | None = None
    checkpoint_sha256: str | None = None
    provenance: dict[str, Any] | None = None
    # -- added on the way to the report
    gap: float | None = None
    ref_kind: str | None = None
    ref_value: float | None = None
    dgap: float | None = None
    label: str | None = None

    @classmethod
    def of(cls, row: Mapping[str, Any]) -> RunRecord:
        """A record of a row (a store row, another record, or a dict with some of the fields);
        a key that is no field is an error, not dropped."""
        if isinstance(row, RunRecord):
            return row
        unknown = set(row) - _FIELDS
        if unknown:
            raise TypeError(f"not run record fields: {', '.join(sorted(unknown))}")
        return cls(**row)

    def with_(self, **changes: Any) -> RunRecord:
        return dataclasses.replace(self, **changes)

    def __getitem__(self, key: str) -> Any:
        if key not in _FIELDS:
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self) -> Iterator[str]:
        return iter(_NAMES)

    def __len__(self) -> int:
        return len(_NAMES)


_NAMES = tuple(f.name for f in dataclasses.fields(RunRecord))
_FIELDS = frozenset(_NAMES)
