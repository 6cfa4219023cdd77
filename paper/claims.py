"""claims.md: one row per claim of the paper — the paper's figure or number, ours (mean ± std
over training seeds, the budget), the verdict and the rule's reason.

Each row also lists the CSV cells its numbers come from (``checks``: file, arm, variant,
column, value), written to ``claims.json``; the CI test reads those CSVs back and compares.
Verdict rules: :mod:`paper.stats` (the header of claims.md repeats them).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from mrta_opt.io import write_atomic
from paper import runs as R, stats

RULES = """Verdict rules (paper/stats.py). The independent unit is the training seed: one value per
seed (a run's final held-out evaluation; in Table 2 each seed's mean over the common instances), mean ± sample
std over seeds.

- *A beats B*: Welch 95 % interval of mean(A) − mean(B) over seeds. **reproduced**: the interval lies wholly on
  the claimed side of 0; **refuted**: wholly on the other side; **inconclusive**: it contains 0.
- *Table 2* (changed): each seed's mean over the instances both arms ran is one value; Welch on those seed means
  (not the 30 instance × seed values as if independent). An arm with one seed (a deterministic solver) is a fixed
  value: one-sample t interval of the other arm's seed means minus it. One seed on each side: **not testable**.
- *A matches B* (changed; T2.1, "matches PSO"): equivalence, two one-sided tests at 5 %: the 90 % Welch interval
  of mean(A) − mean(B) over seed means inside ± 5 % of |mean(B)|: **reproduced**; wholly outside: **refuted**;
  else **inconclusive**.
- *Same checkpoints, two evaluations* (Fig. 9): the same on the paired per-seed differences.
- *Shared quantity* (changed; Fig. 9 (a)): both arms evaluate the same allocation, so the return without movement
  cost is the same by construction: **not testable (by construction)**.
- *Reaches the optimum* (Fig. 6): mean gap to the exact optimum ≤ 2 %: reproduced; ≤ 10 %: inconclusive; else
  refuted.
- *Drop after ~400 epochs* (Fig. 7): per-seed drop of tasks done from the curve's peak to its end; reproduced if
  selection-only drops ≥ 10 % on average (95 % interval above 0) and more than global; not testable when the
  budget's runs are shorter than 400 episodes.
- *Reference bar* (changed; Fig. 10, 10a–10f): the from-scratch reference counts as trained when its mean final
  return is > 0 and ≥ 50 % of the `greedy` solver's mean on the same held-out target instances; otherwise
  **not testable (reference not trained)**.
- *Zero-shot share* (changed; Fig. 10 (a–c)): mean zero-shot / mean from-scratch final return with a delta-method
  95 % interval (seeds of the two arms independent): interval wholly ≥ 70 % (the paper's ≈ 80 %):
  **reproduced**; wholly below: **refuted**; else **inconclusive**.
- *Few-shot* (Fig. 10 (d–f)): the first fine-tuning curve point whose mean reaches the from-scratch final mean;
  reproduced if within 30 % of the from-scratch episodes (paper: 200–300 of 1000), inconclusive if later within
  the fine-tuning budget, refuted if not within budget.
- *Distance-blind ceiling* (new; T2.ceiling, no training): the best distance-blind allocation's eq. 4 score
  (paper/ceiling.py) bounds in expectation every allocator that never sees positions; the unit is
  the instance: 95 % t interval of its mean over the family's instances wholly below the paper's figure:
  **refuted**; wholly above: **reproduced**; else **inconclusive**.
- *A reading reaches the paper's figure* (new; R.*, paper/readings.py): each training seed's share of the proven
  optimum on the reading's own instances (best-of-16 decode) is one value, the paper's being 263.5 / 278.4 (our
  calibrated family's mean optimum); non-inferiority with the 5 % margin: the 95 % t interval of the mean share
  wholly ≥ 95 % of the paper's: **reproduced**; wholly below it: **refuted**; else **inconclusive**.
- Missing runs, modes or fewer than 2 seeds: **not testable**.
- A smoke budget (`tiny`) runs the pipeline only: its verdicts are printed as `smoke: …`, never as results.
"""


@dataclass
class Claim:
    id: str
    figure: str
    claim: str
    paper: str
    ours: str = ""
    verdict: str = stats.NOT_TESTABLE
    reason: str = ""
    budget: str = ""
    checks: list[dict[str, Any]] = field(default_factory=list)
    #: The --only experiment that made the row (a partial report replaces only its own rows).
    experiment: str = ""

    def cite(self, csv: str, arm: str, variant: str, column: str, value: float, digits: int = 1) -> str:
        """Record a CSV cell this claim's text uses; returns it formatted for the text."""
        self.checks.append(
            {
                "csv": csv,
                "arm": arm,
                "variant": variant,
                "column": column,
                "value": value,
                "text": f"{value:.{digits}f}",
            }
        )
        return f"{value:.{digits}f}"

    def mean_pm(self, csv: str, summary: Mapping, arm: str, variant: str, metric: str, digits: int = 1) -> str:
        """ "mean ± std (n seeds)" of ``metric`` from a summary.csv row, cited."""
        row = summary.get((arm, variant))
        if row is None or _nan(row.get(f"{metric}_mean")):
            return "n/a"
        m = self.cite(csv, arm, variant, f"{metric}_mean", float(row[f"{metric}_mean"]), digits)
        s = self.cite(csv, arm, variant, f"{metric}_std", float(row[f"{metric}_std"]), digits)
        return f"{m} ± {s} (n={row['seeds_with_data']}, {row['episodes']} ep.)"

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "figure": self.figure,
            "claim": self.claim,
            "paper": self.paper,
            "ours": self.ours,
            "verdict": self.verdict,
            "reason": self.reason,
            "budget": self.budget,
            "checks": self.checks,
            "experiment": self.experiment or experiment_of(self.id),
        }


def _nan(v: Any) -> bool:
    try:
        return v is None or math.isnan(float(v))
    except (TypeError, ValueError):
        return True


def from_dict(d: Mapping[str, Any]) -> Claim:
    """A claim row from another module's dict (e.g. Table 2's claim_rows)."""
    keys = ("id", "figure", "claim", "paper", "ours", "verdict", "reason", "budget", "experiment")
    c = Claim(**{k: str(d.get(k, "")) for k in keys})
    c.checks = list(d.get("checks", []))
    if not c.verdict:
        c.verdict = stats.NOT_TESTABLE
    return c


def experiment_of(claim_id: str) -> str:
    """The --only experiment a claim id belongs to (rows written before ``experiment`` existed)."""
    cid = str(claim_id)
    if cid.startswith("T2"):
        return "table2"
    digits = "".join(ch for ch in cid.split("-")[0] if ch.isdigit())
    return f"fig{digits}" if digits else ""


def _esc(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def counts(claims: Sequence[Claim]) -> dict[str, int]:
    out: dict[str, int] = {}
    for c in claims:
        out[c.verdict] = out.get(c.verdict, 0) + 1
    return dict(sorted(out.items()))


def shown(verdict: str, smoke: bool) -> str:
    """A verdict as claims.md prints it: bold, or ``smoke: …`` for a smoke budget's runs."""
    return f"smoke: {verdict}" if smoke else f"**{verdict}**"


def anchor(claim_id: str) -> str:
    return "c-" + "".join(ch if ch.isalnum() else "-" for ch in str(claim_id).lower())


def write(out: Path, claims: Sequence[Claim], *, header: str, smoke: bool = False) -> None:
    """claims.md (verdict counts, rules, one short row per claim), claims-detail.md (every
    row's numbers, reason and budget) and claims.json in ``out``."""
    n = counts(claims)
    tally = ", ".join(f"{k} {v}" for k, v in n.items()) or "none"
    if smoke:
        tally = f"smoke run, not results: {tally}"
    lines = [
        f"# The paper's claims, tested\n\n**Verdicts ({len(claims)} claims): {tally}.**\n\n{header}\n",
        "Each row's numbers, reason and budget: [claims-detail.md](claims-detail.md).\n",
        RULES,
        "| id | figure | claim | verdict | detail |",
        "|---|---|---|---|---|",
    ]
    for c in claims:
        lines.append(
            "| "
            + " | ".join(
                _esc(x)
                for x in (
                    c.id,
                    c.figure,
                    c.claim,
                    shown(c.verdict, smoke),
                    f"[{c.id}](claims-detail.md#{anchor(c.id)})",
                )
            )
            + " |"
        )
    write_atomic(out / "claims.md", "\n".join(lines) + "\n")
    detail = [f"# The paper's claims: detail\n\n{header}\n\nVerdict rules: [claims.md](claims.md).\n"]
    for c in claims:
        detail += [
            f'<a id="{anchor(c.id)}"></a>',
            f"## {c.id} — {c.figure}: {_esc(c.claim)}",
            "",
            f"- verdict: {shown(c.verdict, smoke)}",
            f"- paper: {_esc(c.paper)}",
            f"- ours: {_esc(c.ours)}",
            f"- reason: {_esc(c.reason)}",
            f"- budget: {_esc(c.budget)}",
            "",
        ]
    write_atomic(out / "claims-detail.md", "\n".join(detail))
    write_atomic(out / "claims.json", json.dumps([c.to_dict() for c in claims], indent=1) + "\n")


def read(out: Path) -> list[Claim]:
    """The claims of an existing report (``claims.json``), or none."""
    try:
        rows = json.loads((out / "claims.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    return [from_dict(r) for r in rows if isinstance(r, dict)] if isinstance(rows, list) else []


def merge(old: Sequence[Claim], new: Sequence[Claim], rebuilt: Sequence[str], order: Sequence[str]) -> list[Claim]:
    """``new`` (the rows of the experiments in ``rebuilt``) with the rows of ``old`` of every
    other experiment, in ``order``'s experiment order: a partial report keeps the rest."""
    keep = [c for c in old if (c.experiment or experiment_of(c.id)) not in rebuilt]
    rows = keep + list(new)
    rank = {e: i for i, e in enumerate(order)}
    return sorted(rows, key=lambda c: rank.get(c.experiment or experiment_of(c.id), len(rank)))


def check_cell(out: Path, check: Mapping[str, Any]) -> bool:
    """Whether ``check``'s CSV cell holds its value (used by the CI test)."""
    rows = R.read_rows(out / check["csv"])
    for r in rows:
        if r.get("arm") == check["arm"] and r.get("variant") == check["variant"]:
            try:
                return math.isclose(float(r[check["column"]]), float(check["value"]), rel_tol=1e-9, abs_tol=1e-12)
            except (KeyError, ValueError):
                return False
    return False
