"""Sequence Optimization layer (paper §4.3): a pointer network that orders one robot's tasks.

- :mod:`learned.three_layer.sequence.pointer` — the network, the critic and the inference API
  (:class:`~learned.three_layer.sequence.pointer.SequencePolicy`);
- :mod:`learned.three_layer.sequence.train` — REINFORCE training loop (config, seeding, loop, logging);
- :mod:`learned.three_layer.sequence.held_karp` — exact open/closed path optimum (numpy, n <= 20);
- :mod:`learned.three_layer.sequence.evaluate` — gap against Held–Karp (CLI).

Nothing is imported here so that ``held_karp`` stays usable without torch.
"""
