"""Every numeric tolerance of the toolkit, with what it guards."""

#: Capacity slack tolerated for float demands (absolute, per resource): the evaluator, the
#: heuristics and the dynamic policies all accept a load up to capacity + CAPACITY_TOL.
CAPACITY_TOL = 1e-9
#: Smallest change a search counts as an improvement (guards against float-noise cycles).
EPS = 1e-9
