"""The training curve every trainer draws (``curve.png``): one panel per logged quantity,
raw values faint with a moving mean over them, held-out evaluations as points."""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from mrta_opt.io import write_atomic

Row = Mapping[str, Any]


@dataclass(frozen=True)
class Panel:
    """One subplot: ``value`` (a column, a tuple of columns drawn as one line each, or a
    function of a row; empty cells are skipped; None: no training series), smoothed by a
    moving mean when ``smooth``; ``evals`` overlays that column of the eval rows (a tuple:
    one line per column, labelled by ``eval_label``'s entries); ``log`` a log y axis."""

    title: str
    value: str | tuple[str, ...] | Callable[[Row], float | None] | None
    smooth: bool = True
    evals: str | tuple[str, ...] | None = None
    eval_label: str | tuple[str, ...] = "held-out"
    log: bool = False
    marker: str | None = None
    #: y-axis limits (None: matplotlib's)
    ylim: tuple[float, float] | None = None
    #: the y axis's label, and a horizontal reference line (e.g. 0 for a gap)
    ylabel: str = ""
    hline: float | None = None


def _series(rows: Sequence[Row], x: str, value: str | Callable[[Row], float | None]) -> np.ndarray:
    pts = []
    for r in rows:
        if callable(value):
            v = value(r)
        else:
            cell = r.get(value)
            v = None if cell in ("", None) else float(cell)
        if v is not None:
            pts.append((int(r[x]), float(v)))
    return np.array(pts, dtype=float).reshape(-1, 2)


def plot(
    path: Path,
    rows: Sequence[Row],
    panels: Sequence[Panel],
    *,
    title: str = "",
    x: str = "episode",
    evals: Sequence[Row] = (),
    width: float = 5.0,
    unit: str | None = None,
) -> None:
    """Draw ``panels`` of ``rows`` (x axis: column ``x``; ``unit``: what one row is, for the
    moving mean's label, ``x`` when None) into ``path`` (PNG, atomically)."""
    unit = unit or x
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=(width * len(panels), 4), squeeze=False)
    for ax, panel in zip(axes[0], panels):
        if isinstance(panel.value, tuple):  # several columns: one smoothed line each
            for key in panel.value:
                s = _series(rows, x, key)
                if len(s):
                    w = max(1, min(50, len(s) // 10))
                    ax.plot(
                        s[w - 1 :, 0],
                        np.convolve(s[:, 1], np.ones(w) / w, "valid"),
                        lw=1.5,
                        label=f"{key.split('/')[-1]} ({w}-{unit} mean)",
                    )
            ax.set_xlabel(x)
            ax.set_title(panel.title, fontsize=9)
            if panel.ylim:
                ax.set_ylim(*panel.ylim)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8)
            continue
        s = _series(rows, x, panel.value) if panel.value is not None else np.zeros((0, 2))
        if len(s):
            if panel.smooth:
                ax.plot(s[:, 0], s[:, 1], alpha=0.3, lw=0.8, label=panel.title)
                w = max(1, min(50, len(s) // 10))
                ax.plot(s[w - 1 :, 0], np.convolve(s[:, 1], np.ones(w) / w, "valid"), lw=2, label=f"{w}-{unit} mean")
            else:
                ax.plot(s[:, 0], s[:, 1], lw=0.8, marker=panel.marker, label=panel.title)
        if isinstance(panel.evals, str):
            e = _series(evals, x, panel.evals)
            if len(e):
                ax.plot(e[:, 0], e[:, 1], "o-", color="k", label=panel.eval_label)
        elif panel.evals:
            names = panel.eval_label if isinstance(panel.eval_label, tuple) else panel.evals
            for key, name in zip(panel.evals, names):
                e = _series(evals, x, key)
                if len(e):
                    ax.plot(e[:, 0], e[:, 1], marker=".", label=name)
        if panel.hline is not None:
            ax.axhline(panel.hline, color="grey", lw=0.8)
        if panel.ylabel:
            ax.set_ylabel(panel.ylabel)
        if panel.log and len(s) and (s[:, 1] > 0).all():
            ax.set_yscale("log")
        if panel.ylim:
            ax.set_ylim(*panel.ylim)
        ax.set_xlabel(x)
        ax.set_title(panel.title, fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    # tight_layout costs seconds on a busy box; fixed margins do
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.14, top=0.84 if title else 0.9, wspace=0.25)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    write_atomic(path, buf.getvalue())
