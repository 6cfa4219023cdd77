"""Statistics over training seeds and the verdict rules of claims.md.

Every verdict follows from the numbers by one of these rules (stated in claims.md):

- :func:`compare` (arm A better than arm B; "better" = higher, or lower for costs): the
  Welch 95 % interval of mean(A) − mean(B) over the arms' training seeds. *reproduced*: the
  interval lies wholly on the claimed side of 0; *refuted*: wholly on the other side;
  *partly*: it contains 0.
- :func:`compare_paired` (two evaluations of the same checkpoints, Fig. 9): the same on the
  per-seed differences (paired t interval).
- :func:`similar`: the 95 % interval of the paired relative difference lies within ±``tol``
  (reproduced), wholly outside it (refuted), or straddles it (partly).
- Fewer than 2 seeds on either side: *not testable*.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass
from typing import Sequence

from scipy import stats as sps

REPRODUCED, PARTLY, REFUTED, NOT_TESTABLE = "reproduced", "partly", "refuted", "not testable"


def clean(values: Sequence[float]) -> list[float]:
    return [float(v) for v in values if v is not None and not math.isnan(float(v))]


def mean_std(values: Sequence[float]) -> tuple[float, float, int]:
    """Mean, sample standard deviation (0 for one value) and count; NaN mean when empty."""
    v = clean(values)
    if not v:
        return math.nan, math.nan, 0
    return statistics.fmean(v), statistics.stdev(v) if len(v) > 1 else 0.0, len(v)


def pm(values: Sequence[float], digits: int = 1) -> str:
    m, s, n = mean_std(values)
    if n == 0:
        return "n/a"
    return f"{m:.{digits}f} ± {s:.{digits}f} (n={n})"


@dataclass(frozen=True)
class Interval:
    diff: float
    lo: float
    hi: float
    n_a: int
    n_b: int

    def text(self, digits: int = 1) -> str:
        return f"Δ = {self.diff:.{digits}f}, 95 % CI [{self.lo:.{digits}f}, {self.hi:.{digits}f}]"


def welch(a: Sequence[float], b: Sequence[float]) -> Interval | None:
    """Welch 95 % interval of mean(a) − mean(b); None with fewer than 2 values on a side."""
    a, b = clean(a), clean(b)
    if len(a) < 2 or len(b) < 2:
        return None
    va, vb = statistics.variance(a) / len(a), statistics.variance(b) / len(b)
    diff = statistics.fmean(a) - statistics.fmean(b)
    se = math.sqrt(va + vb)
    if se == 0:
        return Interval(diff, diff, diff, len(a), len(b))
    df = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
    t = float(sps.t.ppf(0.975, df))
    return Interval(diff, diff - t * se, diff + t * se, len(a), len(b))


def paired(diffs: Sequence[float]) -> Interval | None:
    """Paired t 95 % interval of the mean of per-seed differences."""
    d = clean(diffs)
    if len(d) < 2:
        return None
    m, s = statistics.fmean(d), statistics.stdev(d)
    h = float(sps.t.ppf(0.975, len(d) - 1)) * s / math.sqrt(len(d))
    return Interval(m, m - h, m + h, len(d), len(d))


def side_verdict(iv: Interval | None, higher_is_better: bool = True) -> tuple[str, str]:
    """(verdict, reason) for a claim that A beats B, from the interval of A − B."""
    if iv is None:
        return NOT_TESTABLE, "fewer than 2 seeds on a side"
    lo, hi = (iv.lo, iv.hi) if higher_is_better else (-iv.hi, -iv.lo)
    word = "higher" if higher_is_better else "lower"
    if lo > 0:
        return REPRODUCED, f"{iv.text()}: {word} on every plausible value (CI excludes 0)"
    if hi < 0:
        return REFUTED, f"{iv.text()}: the other way round (CI excludes 0)"
    lean = "claimed" if (iv.diff > 0) == higher_is_better else "opposite"
    return PARTLY, f"{iv.text()}: CI contains 0 (mean difference in the {lean} direction)"


def compare(a: Sequence[float], b: Sequence[float], higher_is_better: bool = True) -> tuple[str, str, Interval | None]:
    iv = welch(a, b)
    return (*side_verdict(iv, higher_is_better), iv)


def compare_paired(a: Sequence[float], b: Sequence[float],
                   higher_is_better: bool = True) -> tuple[str, str, Interval | None]:
    iv = paired([x - y for x, y in zip(a, b)]) if len(a) == len(b) else None
    return (*side_verdict(iv, higher_is_better), iv)


def similar(a: Sequence[float], b: Sequence[float], tol: float = 0.05) -> tuple[str, str, Interval | None]:
    """Claim: a and b are similar; relative differences (a − b) / |b| per seed, paired."""
    rel = [(x - y) / abs(y) if y else math.nan for x, y in zip(a, b)]
    iv = paired(rel)
    if iv is None:
        return NOT_TESTABLE, "fewer than 2 seeds", None
    text = f"relative Δ = {100 * iv.diff:.1f} %, 95 % CI [{100 * iv.lo:.1f}, {100 * iv.hi:.1f}] %"
    if -tol <= iv.lo and iv.hi <= tol:
        return REPRODUCED, f"{text}: within ±{100 * tol:.0f} %", iv
    if iv.lo > tol or iv.hi < -tol:
        return REFUTED, f"{text}: outside ±{100 * tol:.0f} %", iv
    return PARTLY, f"{text}: straddles ±{100 * tol:.0f} %", iv
