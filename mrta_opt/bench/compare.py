"""Two results stores side by side: per instance set and solver variant, the change in median
gap and in median wall time from a baseline store A to a candidate store B, and whether a
change passes the stated thresholds (``mrta compare``, for CI).

Gaps are computed within each store against its own references (without new relaxation
bounds: cached ones are used), over the instances both stores ran for that solver and set, so
a solver is not scored on an easier subset in one of them.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from mrta_opt.bench.provenance import describe
from mrta_opt.bench.sections import collect
from mrta_opt.bench.store import Store
from mrta_opt.bench.tables import Table


@dataclass(frozen=True)
class Change:
    set_name: str
    solver: str
    instances: int
    gap_a: float | None
    gap_b: float | None
    time_a: float | None
    time_b: float | None
    only: str = ""  # "A" / "B" where the solver ran on this set in one store only

    @property
    def gap_change(self) -> float | None:
        """Percentage points (B − A); positive = worse."""
        if self.gap_a is None or self.gap_b is None:
            return None
        return 100 * (self.gap_b - self.gap_a)

    def time_ratio(self, floor: float) -> float | None:
        if self.time_a is None or self.time_b is None:
            return None
        return max(self.time_b, floor) / max(self.time_a, floor)


@dataclass
class Comparison:
    changes: list[Change]
    commits_a: list[str]
    commits_b: list[str]
    failures: list[str] = field(default_factory=list)


def _per_solver(db: str, sets: Sequence[str] | None) -> tuple[dict[tuple[str, str], dict[str, dict]], list[str]]:
    """(set, label) -> instance sha -> {"gaps": [...], "times": [...]}, and the code versions."""
    with Store(db, readonly=True) as store:
        data = collect(store, bounds=False, sets=sets)
    out: dict[tuple[str, str], dict[str, dict]] = defaultdict(lambda: defaultdict(lambda: {"gaps": [], "times": []}))
    for s in data.sets:
        for r in s.rows:
            cell = out[(s.name, r.label or r.solver)][r.instance_sha256]
            if r.gap is not None:
                cell["gaps"].append(r.gap)
            if r.status == "ok" and r.runtime is not None:
                cell["times"].append(r.runtime)
    commits = Counter(describe(r.code_commit, r.code_dirty, r.code_tree) for r in data.runs)
    return out, [f"{c} ({n} runs)" for c, n in commits.most_common()]


def _median(xs: list[float]) -> float | None:
    return float(np.median(xs)) if xs else None


def compare(
    db_a: str,
    db_b: str,
    *,
    sets: Sequence[str] | None = None,
    max_gap_increase: float | None = None,
    max_time_ratio: float | None = None,
    time_floor: float = 0.01,
) -> Comparison:
    a, commits_a = _per_solver(db_a, sets)
    b, commits_b = _per_solver(db_b, sets)
    changes = []
    for key in sorted(set(a) | set(b)):
        if key not in b or key not in a:
            side = a if key in a else b
            gaps = [g for c in side[key].values() for g in c["gaps"]]
            times = [t for c in side[key].values() for t in c["times"]]
            changes.append(
                Change(
                    key[0],
                    key[1],
                    len(side[key]),
                    _median(gaps) if key in a else None,
                    None if key in a else _median(gaps),
                    _median(times) if key in a else None,
                    None if key in a else _median(times),
                    only="A" if key in a else "B",
                )
            )
            continue
        common = sorted(set(a[key]) & set(b[key]))
        ga = [g for i in common for g in a[key][i]["gaps"]]
        gb = [g for i in common for g in b[key][i]["gaps"]]
        ta = [t for i in common for t in a[key][i]["times"]]
        tb = [t for i in common for t in b[key][i]["times"]]
        changes.append(Change(key[0], key[1], len(common), _median(ga), _median(gb), _median(ta), _median(tb)))
    out = Comparison(changes, commits_a, commits_b)
    for c in changes:
        where = f"{c.set_name or '(no set)'} / {c.solver}"
        dg = c.gap_change
        if max_gap_increase is not None and dg is not None and dg > max_gap_increase + 1e-9:
            out.failures.append(
                f"{where}: median gap {100 * c.gap_a:.2f}% -> {100 * c.gap_b:.2f}% "  # type: ignore[operator]
                f"(+{dg:.2f} pp > --max-gap-increase {max_gap_increase:g})"
            )
        ratio = c.time_ratio(time_floor)
        if max_time_ratio is not None and ratio is not None and ratio > max_time_ratio:
            out.failures.append(
                f"{where}: median time {c.time_a:.3g} s -> {c.time_b:.3g} s "
                f"(x{ratio:.2f} > --max-time-ratio {max_time_ratio:g})"
            )
    return out


def table(cmp: Comparison, time_floor: float = 0.01) -> Table:
    rows = tuple(
        (
            c.set_name,
            c.solver,
            c.instances,
            c.gap_a,
            c.gap_b,
            None if c.gap_change is None else f"{c.gap_change:+.2f} pp",
            c.time_a,
            c.time_b,
            c.time_ratio(time_floor),
            {"A": "only in A", "B": "only in B"}.get(c.only, ""),
        )
        for c in cmp.changes
    )
    return Table(
        "compare",
        "Change from A to B per set and solver (over the instances both ran)",
        (
            "set",
            "solver",
            "instances",
            "median gap A",
            "median gap B",
            "gap change",
            "median time A (s)",
            "median time B (s)",
            "time B/A",
            "note",
        ),
        ("str", "str", "int", "pct", "pct", "str", "num", "num", "num", "str"),
        rows,
    )
