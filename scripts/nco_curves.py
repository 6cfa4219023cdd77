"""The nco validation curves side by side: the REINFORCE run and the behaviour-cloning run,
median greedy-decode gap on the validation set (seeds 100-102) against training instances seen.

    .venv/bin/python scripts/nco_curves.py REINFORCE_VALIDATION.csv CLONE_VALIDATION.csv -o curves.png
"""

from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path

from mrta_opt.io import write_atomic


def rows(path: str) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("reinforce")
    ap.add_argument("clone")
    ap.add_argument("--finetune", default=None, help="a fine-tuning run's validation.csv, drawn from --finetune-at")
    ap.add_argument(
        "--finetune-at", type=float, default=0.0, help="instances the cloned weights it started from had seen"
    )
    ap.add_argument("-o", "--out", required=True)
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rl, bc = rows(args.reinforce), rows(args.clone)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    ax.plot(
        [float(r["instances"]) for r in rl],
        [float(r["median_gap_pct"]) for r in rl],
        marker=".",
        label="REINFORCE (POMO, 8 rollouts): gap to the greedy solver",
    )
    ax.plot(
        [float(r["instances"]) for r in bc],
        [float(r["median_gap_pct"]) for r in bc],
        marker=".",
        label="behaviour cloning: gap to the greedy solver",
    )
    pv = [(float(r["instances"]), float(r["median_gap_to_pyvrp_pct"])) for r in bc if r.get("median_gap_to_pyvrp_pct")]
    if pv:
        ax.plot(*zip(*pv), marker=".", ls="--", label="behaviour cloning: gap to PyVRP (1000 it.)")
    if args.finetune:
        ft = rows(args.finetune)
        ax.plot(
            [args.finetune_at + float(r["instances"]) for r in ft],
            [float(r["median_gap_pct"]) for r in ft],
            marker=".",
            label="fine-tuning from the cloned weights: gap to the greedy solver",
        )
        ax.plot(
            [args.finetune_at + float(r["instances"]) for r in ft],
            [float(r["median_gap_to_pyvrp_pct"]) for r in ft],
            marker=".",
            ls="--",
            label="fine-tuning: gap to PyVRP",
        )
    ax.axhline(0.0, color="grey", lw=0.8)
    ax.set(
        xlabel="training instances seen (cloning: label passes)",
        ylabel="median gap (%)",
        title="nco validation, greedy decode (12 held-out instances)",
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_atomic(Path(args.out), buf.getvalue())


if __name__ == "__main__":
    main()
