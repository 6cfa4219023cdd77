"""Spread across seeds: a solver's mean gap per seed (over the instances it took with that
seed), and the 95 % Student-t interval of those per-seed means. Shown only where a solver ran
at least two seeds; deterministic solvers then show a zero-width interval, which is a result
too."""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any, Callable, Mapping, Sequence

#: Two-sided 95 % Student-t quantiles t(0.975, df) for df = 1..30; beyond, the normal 1.96
#: is within 4 % (df 30: 2.042).
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
         2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
         2.052, 2.048, 2.045, 2.042)


def t975(df: int) -> float:
    if df < 1:
        raise ValueError("df must be >= 1")
    if df <= len(_T975):
        return _T975[df - 1]
    return 2.021 if df <= 40 else 2.000 if df <= 60 else 1.980 if df <= 120 else 1.960


def t_interval(values: Sequence[float]) -> tuple[float, float] | None:
    """(mean, half-width of the 95 % t interval); None for fewer than two values."""
    k = len(values)
    if k < 2:
        return None
    mean = sum(values) / k
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (k - 1))
    return mean, t975(k - 1) * sd / math.sqrt(k)


def seed_spread(rows: Sequence[Mapping[str, Any]], key: Callable[[Mapping[str, Any]], Any],
                value: str = "gap") -> dict[Any, tuple[float, float, int]]:
    """key -> (mean over seeds, 95 % half-width, seeds) of the per-seed mean of ``row[value]``,
    for keys with at least two seeds. Only instances every seed of the key has a value on are
    averaged, so a seed is not scored on an easier subset."""
    per: dict[Any, dict[int, dict[str, float]]] = defaultdict(lambda: defaultdict(dict))
    for r in rows:
        if r.get(value) is not None:
            per[key(r)][int(r["seed"])][r["instance_sha256"]] = float(r[value])
    out = {}
    for k, by_seed in per.items():
        if len(by_seed) < 2:
            continue
        common = set.intersection(*(set(v) for v in by_seed.values()))
        if not common:
            continue
        means = [sum(v[i] for i in common) / len(common) for v in by_seed.values()]
        interval = t_interval(means)
        assert interval is not None  # two seeds or more
        mean, half = interval
        out[k] = (mean, half, len(means))
    return out
