"""The paper's three-layer learned policy (torch side): Global Allocation (§4.1), Individual
Selection (§4.2) and the Sequence Optimization layer (§4.3, in :mod:`learned.three_layer.sequence`).

Split the RL4CO way: :mod:`~learned.three_layer.features` and :mod:`~learned.three_layer.episodes`
(environment side), :mod:`~learned.three_layer.global_allocation`,
:mod:`~learned.three_layer.individual_selection`, :mod:`~learned.three_layer.selection_only`
(policy networks, on :mod:`learned.kit.nets`), :mod:`~learned.three_layer.sac` (algorithm),
:mod:`~learned.three_layer.train` (its loop on :mod:`learned.kit.loop`),
:mod:`~learned.three_layer.checkpoint`, :mod:`~learned.three_layer.policy`,
:mod:`~learned.three_layer.sequencing` and :mod:`~learned.three_layer.plugin` (inference, the
Sequence layer's sequencers and the solver plugin), :mod:`~learned.three_layer.evaluate` (CLI).
Its configs are ``learned/configs/paper-*.toml`` and ``reading-*.toml`` (learned/methods.py).

Nothing is imported here, so the plugin (and ``held_karp``) stay importable without torch.
"""
