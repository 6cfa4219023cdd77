"""The paper's experiments as commands (issue 11): Table 2's learned arms, the ablations of
§5.1 (Fig. 6–9) and the generalization study of §5.2 (Fig. 10), trained by one resumable
queue and reported with one claims table.

    .venv/bin/python -m learned.experiments all --budget full -o reports/paper --jobs 2

Modules: :mod:`~learned.experiments.budget` (named budgets), :mod:`~learned.experiments.runs`
(the training queue), :mod:`~learned.experiments.heldout` (held-out metrics of a checkpoint),
:mod:`~learned.experiments.ablations`, :mod:`~learned.experiments.generalization`,
:mod:`~learned.experiments.table2` (Table 2), :mod:`~learned.experiments.report` (tables and
figures), :mod:`~learned.experiments.stats` (verdict rules), :mod:`~learned.experiments.claims`
(claims.md).
"""
