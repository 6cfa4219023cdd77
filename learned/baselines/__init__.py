"""The old path of the learned baselines (moved in issue 22): ``sac-flat`` is now
:mod:`learned.sac_flat`, ``two-stage`` :mod:`learned.two_stage`. ``flat_sac``, ``flat_train``
and ``plugin`` here are re-exports for importers of the old paths. Nothing is imported here."""
