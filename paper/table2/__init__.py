"""Table 2 of the paper (§5.3), reproduced and extended (issue 11, item 6).

Four instance sets: ``paper-table2`` (Env A, calibrated to Table 2: instances/README.md),
``paper-table2-dynamic`` (Env B, calibrated), ``paper-static`` and ``paper-dynamic``. Per
method and set: total return (the eq. 4 objective), return (rewards − activation costs) and
dis cost (distance cost), each mean ± std, the gap to the set's reference (a proven optimum,
the column-generation bound, ...: :func:`mrta_opt.bench.gaps.references`) and the decision
latency (median seconds per static solve, per allocation round in an episode).

Where the rows come from:

- classical static rows: the benchmark runner into ``<out_dir>/table2.sqlite`` (in git as
  ``table2.sqlite.gz``, restored before a rebuild; every plan
  re-scored by the evaluator); with the ``paper`` budget the ``paper-static`` rows are the
  stored runs of ``<root>/reports/full/results.sqlite`` (10 s per solve, seed 0; GA and PSO at their
  §5.3 defaults, which finish their iteration budgets within it), not rerun;
- dynamic rows: episodes of the simulator through the runner's episode jobs (rolling re-solve
  of the static solvers at ``round_limit`` s per round, the online auction, the nco policy),
  re-scored by replaying their event logs; ``paper-dynamic`` reuses reports/full's episodes
  (1 s per round) and adds the rolling policies those lack;
- learned rows: the checkpoints of the Table 2 training queue,
  ``<runs_dir>/table2-A/{three-layer,sac-flat,two-stage}/seed<k>/checkpoint.pt`` (Env A) and
  ``<runs_dir>/table2-B/{three-layer,two-stage}/seed<k>/checkpoint.pt`` (Env B), every seed,
  through the solvers / policies of those names (their ``checkpoint`` param). On
  ``paper-static`` / ``paper-dynamic`` the same checkpoints run zero-shot (trained on the
  calibrated family), beside the committed checkpoints ``learned/checkpoints/paper-*.pt``.
  No checkpoint: the row says "not trained", never a number.

Spreads: ``std`` is over every run of the row (instances × seeds); for a method with several
seeds (training seeds of the learned arms, solver seeds of GA / PSO) ``seed std`` is the std
of the per-seed means over the instances. Both are :func:`paper.stats.mean_std` with
``ddof`` 0 (population std, :data:`paper.stats.TABLE2_DDOF`), as in the calibration table.

``run(budget, out_dir, root=".")`` writes ``table2.md``, ``table2.csv``, ``table2.tex`` and
``table2.json`` (every run's values: what :func:`claim_rows` reads) in ``out_dir``; every path
it reads (``instances/``, ``reports/full``, relative checkpoints) is under ``root``, handed in
(default: the current directory), never found from this file's place.

Rooms: :mod:`~paper.table2.spec` (the paper's figures, settings, sets, a row's runs),
:mod:`~paper.table2.arms` (which rows a set gets: classical methods, trained checkpoints),
:mod:`~paper.table2.store` (the results store: gzipped copy, stale runs, borrowed bounds),
:mod:`~paper.table2.runner` (:func:`run`), :mod:`~paper.table2.build` (rows from stored runs),
:mod:`~paper.table2.render` (the table files), :mod:`~paper.table2.claims` (claims.md rows).
"""

from paper.table2.build import summarise
from paper.table2.claims import claim_rows
from paper.table2.runner import run
from paper.table2.spec import PAPER, PAPER_SETTINGS, SETS, TINY_SETTINGS, Settings, settings_for
from paper.table2.store import pack_store, unpack_store

__all__ = [
    "PAPER",
    "PAPER_SETTINGS",
    "SETS",
    "TINY_SETTINGS",
    "Settings",
    "claim_rows",
    "pack_store",
    "run",
    "settings_for",
    "summarise",
    "unpack_store",
]
