"""claims.md: one row per claim of the paper — the paper's figure or number, ours (mean ± std
over training seeds, the budget), the verdict and the rule's reason.

Each row also lists the CSV cells its numbers come from (``checks``: file, arm, variant,
column, value), written to ``claims.json``; the CI test reads those CSVs back and compares.
Verdict rules: :mod:`learned.experiments.stats` (the header of claims.md repeats them).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from mrta_opt.io import write_atomic
from learned.experiments import runs as R, stats

RULES = """Verdict rules (learned/experiments/stats.py), applied to the final held-out evaluation of every
training seed (one value per seed; mean ± sample std over seeds):

- *A beats B*: Welch 95 % interval of mean(A) − mean(B). **reproduced**: the interval lies wholly on the
  claimed side of 0; **refuted**: wholly on the other side; **partly**: it contains 0.
- *Same checkpoints, two evaluations* (Fig. 9): the same on the paired per-seed differences.
- *Similar* (Fig. 9 (a)): paired relative difference; reproduced if its 95 % interval lies within ±5 %.
- *Reaches the optimum* (Fig. 6): mean gap to the exact optimum ≤ 2 %: reproduced; ≤ 10 %: partly; else refuted.
- *Drop after ~400 epochs* (Fig. 7): per-seed drop of tasks done from the curve's peak to its end; reproduced if
  selection-only drops ≥ 10 % on average (95 % interval above 0) and more than global; not testable when the
  budget's runs are shorter than 400 episodes.
- *Zero-shot share* (Fig. 10): mean zero-shot final return / mean from-scratch final return; reproduced if
  ≥ 0.7 (≈ 80 % or better), partly if ≥ 0.5, else refuted; not testable when from-scratch training did not
  improve on its untrained start (no reference to be a share of).
- *Few-shot* (Fig. 10): the first fine-tuning curve point whose mean reaches the from-scratch final mean;
  reproduced if within 30 % of the from-scratch episodes (paper: 200–300 of 1000), partly if later within the
  fine-tuning budget, refuted if not within budget.
- Missing runs, modes or fewer than 2 seeds: **not testable**.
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

    def cite(self, csv: str, arm: str, variant: str, column: str, value: float, digits: int = 1) -> str:
        """Record a CSV cell this claim's text uses; returns it formatted for the text."""
        self.checks.append({"csv": csv, "arm": arm, "variant": variant, "column": column, "value": value,
                            "text": f"{value:.{digits}f}"})
        return f"{value:.{digits}f}"

    def mean_pm(self, csv: str, summary: Mapping, arm: str, variant: str, metric: str, digits: int = 1) -> str:
        """"mean ± std (n seeds)" of ``metric`` from a summary.csv row, cited."""
        row = summary.get((arm, variant))
        if row is None or _nan(row.get(f"{metric}_mean")):
            return "n/a"
        m = self.cite(csv, arm, variant, f"{metric}_mean", float(row[f"{metric}_mean"]), digits)
        s = self.cite(csv, arm, variant, f"{metric}_std", float(row[f"{metric}_std"]), digits)
        return f"{m} ± {s} (n={row['seeds_with_data']}, {row['episodes']} ep.)"

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "figure": self.figure, "claim": self.claim, "paper": self.paper, "ours": self.ours,
                "verdict": self.verdict, "reason": self.reason, "budget": self.budget, "checks": self.checks}


def _nan(v: Any) -> bool:
    try:
        return v is None or math.isnan(float(v))
    except (TypeError, ValueError):
        return True


def from_dict(d: Mapping[str, Any]) -> Claim:
    """A claim row from another module's dict (e.g. Table 2's claim_rows)."""
    keys = ("id", "figure", "claim", "paper", "ours", "verdict", "reason", "budget")
    c = Claim(**{k: str(d.get(k, "")) for k in keys})
    c.checks = list(d.get("checks", []))
    if not c.verdict:
        c.verdict = stats.NOT_TESTABLE
    return c


def _esc(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def write(out: Path, claims: Sequence[Claim], *, header: str) -> None:
    """claims.md and claims.json in ``out``."""
    lines = [f"# The paper's claims, tested\n\n{header}\n\n{RULES}\n",
             "| id | figure | claim | paper | ours | verdict | reason | budget |", "|---|---|---|---|---|---|---|---|"]
    for c in claims:
        lines.append("| " + " | ".join(_esc(x) for x in (c.id, c.figure, c.claim, c.paper, c.ours, f"**{c.verdict}**",
                                                          c.reason, c.budget)) + " |")
    counts: dict[str, int] = {}
    for c in claims:
        counts[c.verdict] = counts.get(c.verdict, 0) + 1
    lines.append("\nVerdicts: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + "\n")
    write_atomic(out / "claims.md", "\n".join(lines))
    write_atomic(out / "claims.json", json.dumps([c.to_dict() for c in claims], indent=1) + "\n")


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
