"""The learned methods (torch side), each a sibling folder on one kit (issue 22):

- :mod:`learned.kit` — what every method shares: the training loop, the run folder, the
  checkpoint reader, the solver adapter, the config base, the replay buffer, network pieces;
- :mod:`learned.three_layer` — the paper's three layers (Global Allocation, Individual
  Selection, and the Sequence layer in :mod:`learned.three_layer.sequence`);
- :mod:`learned.two_stage` — the two-stage baseline, a configuration of three-layer;
- :mod:`learned.sac_flat` — the flat discrete SAC baseline;
- :mod:`learned.nco` — neural construction (attention encoder, pointer decoder, POMO).

:mod:`learned.methods` is the registry (config type, trainer, loop, solvers, policies, configs);
the configs are in ``learned/configs/``, the committed checkpoints in ``learned/checkpoints/``.
The modules at this package's root and in ``learned/sequence/`` and ``learned/baselines/`` are
the old paths, kept as re-export shims. ``mrta_opt`` never imports this package.
"""
