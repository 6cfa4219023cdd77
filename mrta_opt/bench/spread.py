"""Spread across seeds: a solver's mean gap per seed (over the instances it took with that
seed), and the 95 % Student-t interval of those per-seed means. Shown only where a solver ran
at least two seeds; deterministic solvers then show a zero-width interval, which is a result
too."""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any, Callable, Mapping, Sequence


def t975(df: int) -> float:
    """The two-sided 95 % Student-t quantile t(0.975, df) (scipy)."""
    from scipy.stats import t

    if df < 1:
        raise ValueError("df must be >= 1")
    return float(t.ppf(0.975, df))


def t_interval(values: Sequence[float]) -> tuple[float, float] | None:
    """(mean, half-width of the 95 % t interval); None for fewer than two values."""
    k = len(values)
    if k < 2:
        return None
    mean = sum(values) / k
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (k - 1))
    return mean, t975(k - 1) * sd / math.sqrt(k)


def seed_spread(
    rows: Sequence[Mapping[str, Any]], key: Callable[[Mapping[str, Any]], Any], value: str = "gap"
) -> dict[Any, tuple[float, float, int]]:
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
