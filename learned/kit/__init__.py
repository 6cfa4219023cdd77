"""What every learned method shares (issue 22): a method is its networks, its acting and its
losses on this kit.

- :mod:`learned.kit.checkpoint` — the one checkpoint reader and the one ``CheckpointError``;
- :mod:`learned.kit.config` — the config base (TOML / dict round trip, unknown keys refused);
- :mod:`learned.kit.runfolder` — the run folder (checks, CSV logs, ``run.json``, stop request);
- :mod:`learned.kit.curve` — ``curve.png``;
- :mod:`learned.kit.replay` — the replay buffer and the soft target update;
- :mod:`learned.kit.lockstep` — E simulators stepped in lockstep, transitions held until their
  next state (or the end) is known;
- :mod:`learned.kit.loop` — the one training loop (seed, build, resume, act, update, evaluate,
  checkpoint, the CLI summary) and the one resume state;
- :mod:`learned.kit.solver` — a policy as a solver (and its "+ls" variant) and as a simulator policy;
- :mod:`learned.kit.diagnostics` — the training diagnostics (entropy / log M, top-π, critic R²);
- :mod:`learned.kit.nets` — network pieces (the embedding MLP, masked logits, categorical entropy);
- :mod:`learned.kit.progress` — what a training run says while it runs (bar or heartbeat lines);
- :mod:`learned.kit.provenance` — the checkpoint a learned solver's stored runs record.

The registry of methods (config type, trainer, loop, solvers, policies) is :mod:`learned.methods`.

Nothing is imported here, so the torch-free pieces (runfolder, config) stay torch-free.
"""
