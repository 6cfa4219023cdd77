"""Statistics over training seeds and the verdict rules of claims.md.

Every verdict follows from the numbers by one of these rules (stated in claims.md):

- :func:`compare` (arm A better than arm B; "better" = higher, or lower for costs): the
  Welch 95 % interval of mean(A) − mean(B) over the arms' training seeds. *reproduced*: the
  interval lies wholly on the claimed side of 0; *refuted*: wholly on the other side;
  *inconclusive*: it contains 0.
- :func:`compare_paired` (two evaluations of the same checkpoints, Fig. 9): the same on the
  per-seed differences (paired t interval).
- :func:`similar`: the 95 % interval of the paired relative difference lies within ±``tol``
  (reproduced), wholly outside it (refuted), or straddles it (inconclusive).
- :func:`equivalent` ("A matches B"): the 90 % Welch interval of mean(A) − mean(B) (two
  one-sided tests at 5 %) inside ± ``margin`` × |mean(B)|: reproduced; wholly outside that
  band: refuted; else inconclusive.
- :func:`per_seed_compare`: arms measured on instances × seeds (Table 2): each seed's mean over
  the common instances is one value (the seed is the independent unit; the instances are a
  fixed set), then :func:`compare` (or a one-sample interval against an arm with one seed).
- :func:`absolute_verdict`: a figure within ±10 % of the paper's: reproduced; within ±25 %:
  inconclusive; beyond: refuted (Table 2's absolute claims).
- :func:`share`: mean(A) / mean(B) with a delta-method 95 % interval (Welch degrees of freedom).
- :data:`BY_CONSTRUCTION`: both arms share the measured quantity, so it cannot differ.
- Fewer than 2 seeds on either side: *not testable*.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass
from typing import Sequence

from scipy import stats as sps

REPRODUCED, INCONCLUSIVE, REFUTED, NOT_TESTABLE = "reproduced", "inconclusive", "refuted", "not testable"
#: The interval straddles the rule's line (was "partly").
PARTLY = INCONCLUSIVE
#: Both arms share the measured quantity (e.g. the same allocation evaluated twice): the
#: difference is 0 whatever the method does.
BY_CONSTRUCTION = "not testable (by construction)"
#: The reference a share or a match is measured against did not clear its bar.
REFERENCE_NOT_TRAINED = "not testable (reference not trained)"
VERDICTS = (REPRODUCED, INCONCLUSIVE, REFUTED, NOT_TESTABLE, BY_CONSTRUCTION, REFERENCE_NOT_TRAINED)
#: Equivalence margin of "matches" claims: ± this share of the reference arm's mean.
EQUIVALENCE_MARGIN = 0.05
#: Fig. 10's reference bar: from-scratch training must reach this share of the greedy solver's
#: mean final return on the same held-out instances to count as trained.
REFERENCE_BAR = 0.5
#: Fig. 10's zero-shot line (the paper's "≈ 80 %", with its imprecision).
SHARE_LINE = 0.7


def clean(values: Sequence[float]) -> list[float]:
    return [float(v) for v in values if v is not None and not math.isnan(float(v))]


#: ``ddof`` of Table 2's spreads (see :func:`mean_std`).
TABLE2_DDOF = 0


def mean_std(values: Sequence[float], *, ddof: int = 1) -> tuple[float, float, int]:
    """Mean, standard deviation (0 for one value) and count; NaN mean when empty.

    The one meaning of "std" in the paper's reports: the standard deviation of the values
    handed in, with ``ddof`` 1 (sample std, the default) where the values are replicates
    (training seeds: the ± bands of Fig. 6–10, ``summary.csv``'s ``*_std``, claims.md's
    "mean ± std (n seeds)"), and ``ddof`` 0 (population std, :data:`TABLE2_DDOF`) for Table 2's
    "mean ± std over every run of a row" (instances × seeds) and its "seeds ±" (over the
    per-seed means), as in the paper's Table 2 and the calibration table (instances/README.md).
    Both are the meanings the committed reports use; the intervals and verdicts below never use
    the population std."""
    if ddof not in (0, 1):
        raise ValueError(f"ddof: expected 0 or 1, got {ddof!r}")
    v = clean(values)
    if not v:
        return math.nan, math.nan, 0
    if len(v) == 1:
        return v[0], 0.0, 1
    return statistics.fmean(v), statistics.stdev(v) if ddof == 1 else statistics.pstdev(v), len(v)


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


def welch(a: Sequence[float], b: Sequence[float], level: float = 0.95) -> Interval | None:
    """Welch ``level`` interval of mean(a) − mean(b); None with fewer than 2 values on a side."""
    a, b = clean(a), clean(b)
    if len(a) < 2 or len(b) < 2:
        return None
    va, vb = statistics.variance(a) / len(a), statistics.variance(b) / len(b)
    diff = statistics.fmean(a) - statistics.fmean(b)
    se = math.sqrt(va + vb)
    if se == 0:
        return Interval(diff, diff, diff, len(a), len(b))
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    t = float(sps.t.ppf(0.5 + level / 2, df))
    return Interval(diff, diff - t * se, diff + t * se, len(a), len(b))


def paired(diffs: Sequence[float], level: float = 0.95) -> Interval | None:
    """Paired t ``level`` interval of the mean of per-seed differences."""
    d = clean(diffs)
    if len(d) < 2:
        return None
    m, s = statistics.fmean(d), statistics.stdev(d)
    h = float(sps.t.ppf(0.5 + level / 2, len(d) - 1)) * s / math.sqrt(len(d))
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
    return INCONCLUSIVE, f"{iv.text()}: CI contains 0 (mean difference in the {lean} direction)"


def compare(a: Sequence[float], b: Sequence[float], higher_is_better: bool = True) -> tuple[str, str, Interval | None]:
    iv = welch(a, b)
    return (*side_verdict(iv, higher_is_better), iv)


def compare_paired(
    a: Sequence[float], b: Sequence[float], higher_is_better: bool = True
) -> tuple[str, str, Interval | None]:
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
    return INCONCLUSIVE, f"{text}: straddles ±{100 * tol:.0f} %", iv


def equivalent(
    a: Sequence[float], b: Sequence[float], margin: float = EQUIVALENCE_MARGIN
) -> tuple[str, str, Interval | None]:
    """Claim: A matches B. Equivalence within ± ``margin`` × |mean(B)| by the 90 % Welch
    interval of mean(A) − mean(B) (TOST at 5 %)."""
    a, b = clean(a), clean(b)
    if len(a) < 2 and len(b) < 2 or not a or not b:
        return NOT_TESTABLE, "fewer than 2 seeds on both sides", None
    if len(a) >= 2 and len(b) >= 2:
        iv = welch(a, b, level=0.90)
    else:  # one side a single value (a deterministic solver): one-sample interval against it
        iv = paired([x - b[0] for x in a], 0.90) if len(b) == 1 else paired([a[0] - y for y in b], 0.90)
    assert iv is not None
    band = margin * abs(statistics.fmean(b))
    text = f"Δ = {iv.diff:.1f}, 90 % CI [{iv.lo:.1f}, {iv.hi:.1f}], margin ±{band:.1f} (±{100 * margin:.0f} %)"
    if -band <= iv.lo and iv.hi <= band:
        return REPRODUCED, f"{text}: CI inside the margin (equivalent)", iv
    if iv.lo > band or iv.hi < -band:
        return REFUTED, f"{text}: CI wholly outside the margin", iv
    return INCONCLUSIVE, f"{text}: CI crosses the margin", iv


def seed_means(values: Sequence[tuple[int, str, float]], instances: set[str] | None = None) -> dict[int, float]:
    """(seed, instance, value) rows -> each seed's mean over ``instances`` (default: all)."""
    acc: dict[int, list[float]] = {}
    for seed, inst, v in values:
        if v is None or (isinstance(v, float) and math.isnan(v)) or (instances is not None and inst not in instances):
            continue
        acc.setdefault(seed, []).append(float(v))
    return {k: statistics.fmean(v) for k, v in sorted(acc.items())}


def per_seed_compare(
    a: Sequence[tuple[int, str, float]],
    b: Sequence[tuple[int, str, float]],
    higher_is_better: bool = True,
    *,
    equivalence: float | None = None,
) -> tuple[str, str, Interval | None, tuple[list[float], list[float]]]:
    """A vs B measured on instances × seeds: one value per seed (its mean over the instances both
    arms have), then :func:`compare` (``equivalence``: :func:`equivalent` with that margin). An
    arm with a single seed (a deterministic solver) is a fixed value: one-sample interval of
    the other arm's seed means minus it. Returns (verdict, reason, interval, (A's, B's seed means))."""
    common = {i for _, i, _ in a} & {i for _, i, _ in b}
    ma, mb = list(seed_means(a, common).values()), list(seed_means(b, common).values())
    unit = f"unit: training/solver seed (each seed's mean over {len(common)} common instances)"
    if not common:
        return NOT_TESTABLE, "no common instances", None, (ma, mb)
    if len(ma) < 2 and len(mb) < 2:
        return NOT_TESTABLE, f"one seed on each side: no independent replicates ({unit})", None, (ma, mb)
    if equivalence is not None:
        v, why, iv = equivalent(ma, mb, equivalence)
        return v, f"{why}; {unit}", iv, (ma, mb)
    if len(ma) >= 2 and len(mb) >= 2:
        v, why, iv = compare(ma, mb, higher_is_better)
        return v, f"{why}; Welch over {len(ma)} vs {len(mb)} seed means, {unit}", iv, (ma, mb)
    one, many, sign = (mb[0], ma, 1.0) if len(mb) == 1 else (ma[0], mb, -1.0)
    iv = paired([sign * (x - one) for x in many])
    v, why = side_verdict(iv, higher_is_better)
    return v, f"{why}; {len(many)} seed means against the single-seed arm's value, {unit}", iv, (ma, mb)


def absolute_verdict(ours: float, paper: float) -> tuple[str, str]:
    """A figure against the paper's (Table 2's absolute claims): reproduced within ±10 % of the
    paper's figure (the calibration's tolerance), inconclusive within ±25 %, refuted beyond."""
    err = ours / paper - 1.0
    if abs(err) <= 0.10:
        return REPRODUCED, f"{100 * err:+.1f} % from the paper's figure (within ±10 %)"
    if abs(err) <= 0.25:
        return INCONCLUSIVE, f"{100 * err:+.1f} % from the paper's figure (within ±25 %, beyond ±10 %)"
    return REFUTED, f"{100 * err:+.1f} % from the paper's figure (beyond ±25 %)"


def share(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float] | None:
    """mean(a) / mean(b) and its delta-method 95 % interval (a and b independent samples,
    Welch degrees of freedom); None with fewer than 2 values on a side or mean(b) = 0."""
    a, b = clean(a), clean(b)
    if len(a) < 2 or len(b) < 2:
        return None
    ma, mb = statistics.fmean(a), statistics.fmean(b)
    if mb == 0:
        return None
    r = ma / mb
    va, vb = statistics.variance(a) / len(a), statistics.variance(b) / len(b)
    ta, tb = va / mb**2, r**2 * vb / mb**2  # var(a/mb) and var(r · b/mb)
    se = math.sqrt(ta + tb)
    if se == 0:
        return r, r, r
    den = (ta**2 / (len(a) - 1) if ta else 0.0) + (tb**2 / (len(b) - 1) if tb else 0.0)
    df = (ta + tb) ** 2 / den if den else float(len(a) + len(b) - 2)
    t = float(sps.t.ppf(0.975, df))
    return r, r - t * se, r + t * se


def share_verdict(
    zero_shot: Sequence[float],
    scratch: Sequence[float],
    reference: float | None,
    line: float = SHARE_LINE,
    bar: float = REFERENCE_BAR,
) -> tuple[str, str]:
    """Fig. 10's zero-shot claim: the share zero-shot / from-scratch is at least ``line``.
    The from-scratch mean must clear ``bar`` × the reference (the greedy solver's mean on the
    same instances) and be > 0, else :data:`REFERENCE_NOT_TRAINED`; the share's 95 % interval
    wholly ≥ ``line``: reproduced, wholly below: refuted, else inconclusive."""
    ok, why = reference_ok(scratch, reference, bar)
    if not ok:
        return REFERENCE_NOT_TRAINED, why
    sh = share(zero_shot, scratch)
    if sh is None:
        return NOT_TESTABLE, "fewer than 2 seeds on a side"
    r, lo, hi = sh
    text = f"share {100 * r:.0f} %, 95 % CI [{100 * lo:.0f}, {100 * hi:.0f}] %; {why}"
    if lo >= line:
        return REPRODUCED, f"{text}: CI ≥ {100 * line:.0f} %"
    if hi < line:
        return REFUTED, f"{text}: CI below {100 * line:.0f} %"
    return INCONCLUSIVE, f"{text}: CI straddles {100 * line:.0f} %"


def reference_ok(scratch: Sequence[float], reference: float | None, bar: float = REFERENCE_BAR) -> tuple[bool, str]:
    """Whether from-scratch training clears the bar: mean > 0 and ≥ ``bar`` × ``reference``."""
    m, _, n = mean_std(scratch)
    if reference is None or math.isnan(reference) or n == 0:
        return False, "no greedy reference or no from-scratch runs"
    need = max(bar * reference, 0.0)
    text = f"from scratch {m:.1f} vs greedy {reference:.1f} (bar: ≥ {100 * bar:.0f} % of greedy and > 0)"
    if m > 0 and m >= need:
        return True, text
    return False, text + ": from-scratch training did not clear it"
