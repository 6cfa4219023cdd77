"""The paper's experiments as commands (issue 11): Table 2's learned arms, the ablations of
§5.1 (Fig. 6–9) and the generalization study of §5.2 (Fig. 10), trained by one resumable
queue and reported with one claims table.

    .venv/bin/python -m paper all --budget full -o reports/paper --jobs 2

Modules: :mod:`~paper.budget` (named budgets), :mod:`~paper.runs`
(the training queue), :mod:`~paper.heldout` (held-out metrics of a checkpoint),
:mod:`~paper.ablations`, :mod:`~paper.generalization`,
:mod:`~paper.table2` (Table 2), :mod:`~paper.report` (tables and
figures), :mod:`~paper.stats` (verdict rules), :mod:`~paper.claims`
(claims.md).
"""
