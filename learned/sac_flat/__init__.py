"""The flat discrete SAC baseline ``sac-flat`` (paper §5.3 (3)): one state vector and M + 1
actions per task, registered as a solver and simulator policy by :mod:`learned.sac_flat.plugin`.

Config, networks, losses, decode and the checkpoint in :mod:`learned.sac_flat.sac`; the training
loop (on :mod:`learned.kit.loop`) in :mod:`learned.sac_flat.train`; configs
``learned/configs/sac_flat/sac-flat.toml`` and ``sac-flat-dynamic.toml``. It reuses the three-layer
method's environment side (:mod:`learned.three_layer.features`, :mod:`~learned.three_layer.episodes`:
the same instance stream and held-out seeds), its Global layer's SATM mixer, its config
fields (:class:`~learned.three_layer.config.TrainConfig`) and its Sequence layers
(:mod:`learned.three_layer.sequencing`), so the comparison is on the policy alone.
Nothing is imported here.
"""
