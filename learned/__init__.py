"""The paper's three-layer learned policy (torch side): Global Allocation (§4.1), Individual
Selection (§4.2) and the Sequence Optimization layer (§4.3, in :mod:`learned.sequence`).

Split the RL4CO way: :mod:`learned.features` and :mod:`learned.episodes` (environment side),
:mod:`learned.nets`, :mod:`learned.global_allocation`, :mod:`learned.individual_selection`
(policy networks), :mod:`learned.sac` (algorithm), :mod:`learned.train` (training loop),
:mod:`learned.policy` / :mod:`learned.plugin` (inference and the solver plugin).
``mrta_opt`` never imports this package.
"""
