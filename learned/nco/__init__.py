"""``nco``: a neural construction policy for the allocation problem (attention encoder over
tasks and robots, a robot × task pointer decoder, REINFORCE with a POMO shared baseline).

Modules: :mod:`features` (per-instance normalised node features, dihedral augmentation),
:mod:`model` (encoder + decoder, torch), :mod:`rollout` (the batched construction state and
the eq. 4 reward in torch), :mod:`config` (the frozen training config), :mod:`train`
(the training loop), :mod:`checkpoint`, :mod:`infer` (the numpy decoder used at inference),
:mod:`plugin` (solvers ``nco`` / ``nco+ls`` and the simulator policy ``nco``).

It is not the paper's method: the paper's three-layer policy stays in :mod:`learned` as
``three-layer``; this is the method the routing literature uses (Kool et al. 2019,
Kwon et al. 2020), adapted to heterogeneous robots with K capacity resources, activation
costs and prize collection.
"""
