"""What every experiment writes from its runs' curves: ``curves.csv`` (every curve point of
every seed), ``final.csv`` (each seed's last point and its status), ``summary.csv`` (mean and
standard deviation over seeds of the final points, per arm) and ``table.md``, plus figures of
the curves as mean ± std bands over seeds (PNG and PDF, matplotlib Agg).

Claims read their numbers from ``summary.csv`` / ``final.csv`` rows (:func:`cell`), so the
numbers in claims.md are the CSVs' numbers.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from mrta_opt.io import write_atomic
from paper import heldout, runs as R, stats

METRIC_LABELS = {
    "objective": "final return (eq. 4)",
    "return": "return without movement cost",
    "dis_cost": "movement (distance) cost",
    "tasks_done": "tasks done",
    "robots": "robots deployed",
    "cost_per_task": "movement cost per executed task",
}


@dataclass
class Arm:
    """One line of a figure: an arm of an experiment evaluated with one variant."""

    name: str
    runs: list[R.Run]
    variant: str = "default"
    label: str = ""
    curves: dict[int, list[dict[str, float]]] = field(default_factory=dict)
    status: dict[int, str] = field(default_factory=dict)

    def load(self, runs_dir: str | Path) -> Arm:
        for r in self.runs:
            self.curves[r.seed] = R.curve(r, runs_dir, self.variant)
            self.status[r.seed] = R.status(r, runs_dir)
        return self

    def final(self, seed: int) -> dict[str, float] | None:
        c = self.curves.get(seed) or []
        return c[-1] if c else None

    def finals(self, metric: str) -> list[float]:
        return [f[metric] for s in sorted(self.curves) if (f := self.final(s)) is not None]

    def at(self, episode: int, metric: str) -> list[float]:
        return [r[metric] for s in sorted(self.curves) for r in self.curves[s] if int(r["episode"]) == episode]

    @property
    def title(self) -> str:
        return self.label or (self.name if self.variant == "default" else f"{self.name} ({self.variant})")


@dataclass
class Tables:
    """A built report's own tables (``<experiment>/curves.csv`` and ``final.csv``): what
    ``report --from-tables`` rebuilds the figures and claims from when the training runs are
    not on this machine (runs/ is not in git)."""

    curves: list[dict[str, str]]
    finals: list[dict[str, str]]

    @classmethod
    def read(cls, folder: Path) -> Tables:
        curves = R.read_rows(folder / "curves.csv")
        if not curves:
            from mrta_opt.errors import InputError

            raise InputError(str(folder / "curves.csv"), "missing or empty: nothing to rebuild from")
        return cls(curves, R.read_rows(folder / "final.csv"))

    def fill(self, arm: Arm) -> Arm:
        for r in arm.runs:
            rows = [
                x
                for x in self.curves
                if x["arm"] == arm.name and x["variant"] == arm.variant and int(x["seed"]) == r.seed
            ]
            arm.curves[r.seed] = [
                {
                    k: (float(v) if v not in ("", None) else math.nan)
                    for k, v in x.items()
                    if k not in ("arm", "variant", "seed")
                }
                for x in rows
            ]
            st = next(
                (
                    x["status"]
                    for x in self.finals
                    if x["arm"] == arm.name and x["variant"] == arm.variant and int(x["seed"]) == r.seed
                ),
                None,
            )
            arm.status[r.seed] = st or ("done" if rows else "missing")
        return arm


def load_arms(arms: Sequence[Arm], source: str | Path | Tables) -> list[Arm]:
    """Each arm's curves from the runs folder ``source``, or from a report's :class:`Tables`."""
    if isinstance(source, Tables):
        return [source.fill(a) for a in arms]
    return [a.load(source) for a in arms]


# --------------------------------------------------------------------------- tables
def write_tables(out: Path, arms: Sequence[Arm], *, extra_summary: Sequence[Mapping[str, Any]] = ()) -> dict:
    """curves.csv, final.csv, summary.csv and table.md in ``out``; returns the summary rows
    keyed by (arm, variant)."""
    out.mkdir(parents=True, exist_ok=True)
    curve_rows, final_rows, summary = [], [], {}
    for a in arms:
        for seed in sorted(a.curves):
            for r in a.curves[seed]:
                curve_rows.append({"arm": a.name, "variant": a.variant, "seed": seed, **r})
            f = a.final(seed)
            final_rows.append(
                {"arm": a.name, "variant": a.variant, "seed": seed, "status": a.status[seed], **(f or {})}
            )
        row: dict[str, Any] = {
            "arm": a.name,
            "variant": a.variant,
            "label": a.title,
            "seeds_with_data": len(a.finals("objective")),
            "seeds_done": sum(1 for s in a.status.values() if s == "done"),
            "episodes": min((int(f["episode"]) for s in a.curves if (f := a.final(s))), default=0),
            "target_episodes": a.runs[0].episodes if a.runs else 0,
        }
        for m in heldout.METRICS:
            mean, sd, _ = stats.mean_std(a.finals(m))
            row[f"{m}_mean"], row[f"{m}_std"] = mean, sd
        summary[(a.name, a.variant)] = row
    cols = ("arm", "variant", "seed", "episode", *heldout.METRICS, "instances", "train_wall_s", "eval_s")
    R.write_rows(out / "curves.csv", cols, curve_rows)
    R.write_rows(
        out / "final.csv", ("arm", "variant", "seed", "status", "episode", *heldout.METRICS, "train_wall_s"), final_rows
    )
    scols = ["arm", "variant", "label", "seeds_with_data", "seeds_done", "episodes", "target_episodes"]
    scols += [f"{m}_{s}" for m in heldout.METRICS for s in ("mean", "std")]
    rows = list(summary.values()) + list(extra_summary)
    R.write_rows(out / "summary.csv", scols, rows)
    write_atomic(out / "table.md", markdown_table(rows))
    # what claims read: the rounded numbers exactly as the CSV holds them
    return {(r["arm"], r["variant"]): _as_read(r) for r in rows}


def _as_read(row: Mapping[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in row.items():
        c = R.fmt(v)
        try:
            out[k] = float(c) if isinstance(v, float) else v
        except ValueError:
            out[k] = v
    return out


def markdown_table(rows: Sequence[Mapping[str, Any]]) -> str:
    head = (
        "arm",
        "seeds (done)",
        "episodes",
        "final return",
        "return",
        "dis cost",
        "tasks done",
        "robots",
        "cost / task",
    )
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [
            r.get("label") or r["arm"],
            f"{r.get('seeds_with_data', '')} ({r.get('seeds_done', '')})",
            f"{r.get('episodes', '')} / {r.get('target_episodes', '')}",
        ]
        for m in heldout.METRICS:
            mean, sd = r.get(f"{m}_mean"), r.get(f"{m}_std")
            cells.append(
                "n/a"
                if mean is None or (isinstance(mean, float) and math.isnan(mean))
                else f"{float(R.fmt(mean)):.2f} ± {float(R.fmt(sd)):.2f}"
            )
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines) + "\n"


def cell(summary: Mapping, arm: str, variant: str, column: str) -> float:
    row = summary.get((arm, variant))
    return math.nan if row is None else float(row.get(column, math.nan))


# -------------------------------------------------------------------------- figures
def band_figure(
    path: Path,
    arms: Sequence[Arm],
    metrics: Sequence[str],
    title: str,
    *,
    hlines: Mapping[str, tuple[float, str]] | None = None,
) -> list[str]:
    """One panel per metric: per arm the mean over seeds at each episode and a ± std band.
    ``hlines``: metric -> (value, label) drawn as a dashed line (e.g. the exact optimum).
    Writes ``path`` .png and .pdf; returns their names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.4), squeeze=False)
    for ax, metric in zip(axes[0], metrics):
        for a in arms:
            eps = sorted({int(r["episode"]) for c in a.curves.values() for r in c})
            if not eps:
                continue
            mean, sd = [], []
            for e in eps:
                m, s, _ = stats.mean_std(a.at(e, metric))
                mean.append(m)
                sd.append(s)
            mean_a, sd_a = np.array(mean), np.array(sd)
            (line,) = ax.plot(eps, mean_a, marker="o", ms=3, label=f"{a.title} (n={len(a.finals(metric))})")
            ax.fill_between(eps, mean_a - sd_a, mean_a + sd_a, alpha=0.2, color=line.get_color())
        if hlines and metric in hlines:
            v, label = hlines[metric]
            ax.axhline(v, ls="--", color="k", lw=1, label=label)
        ax.set_xlabel("training episode")
        ax.set_title(METRIC_LABELS.get(metric, metric), fontsize=10)
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path, legend_below(fig, axes[0]))


def legend_below(fig: Any, axes: Sequence[Any]) -> Any:
    """One legend for every panel, under the panels (outside the axes: inside them it hid the
    curves, and Fig. 7's ran off the image); returns it (None without labels)."""
    seen: dict[str, Any] = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(label, h)
    fig.tight_layout()
    if not seen:
        return None
    return fig.legend(
        list(seen.values()),
        list(seen),
        loc="upper center",
        bbox_to_anchor=(0.5, 0.0),
        ncol=min(3, len(seen)),
        fontsize=7,
        frameon=False,
    )


def save_figure(fig: Any, path: Path, legend: Any = None) -> list[str]:
    """``path`` .png and .pdf, cropped to what is drawn (the legend below the axes included)."""
    import matplotlib.pyplot as plt

    names = []
    # the figure's own artists (suptitle, the legend below the axes) all count in the tight box
    assert legend is None or legend in fig.legends
    for ext in ("png", "pdf"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=110, bbox_inches="tight", metadata=_META[ext])
        write_atomic(path.with_suffix(f".{ext}"), buf.getvalue())
        names.append(path.with_suffix(f".{ext}").name)
    plt.close(fig)
    return names


#: No creation date in the files: the same curves give the same bytes.
_META: dict[str, dict[str, Any]] = {"png": {"Software": None}, "pdf": {"CreationDate": None}}
