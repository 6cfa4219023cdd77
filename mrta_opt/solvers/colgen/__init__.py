"""Column generation and branch-and-price over routes (set packing per class of identical robots).

* :mod:`.problem` — robot classes, routes (columns) and their arcs;
* :mod:`.ng` — ng-route neighbourhoods and their memory transitions;
* :mod:`.completion` — completion bounds that prune labels;
* :mod:`.labels` — the labelling algorithm (pricing of one class);
* :mod:`.pricing` — reduced-cost data from master duals and branching decisions;
* :mod:`.master` — the restricted master on HiGHS (LP and MIP over generated columns);
* :mod:`.cg` — the column-generation loop (Wentges smoothing, Lagrangian bound) and
  :func:`~.cg.colgen_bound`;
* :mod:`.branching` — branching decisions (class counts, class–task, class arcs);
* :mod:`.bnp` — the ``bnp`` solver.
"""
