"""The two-stage RL baseline ``two-stage`` (paper §5.3 (5), ref. [11]): "integrates coordinates
into robot and task attributes, combining intrinsic and spatial information. During individual
selection, tasks are chosen sequentially using a seq2seq-like approach." Reference [11] is not
specified further, so it is read as a configuration of the three-layer machinery (no code of its
own), trained by the ordinary three-layer trainer with the paper configs' budget
(``learned/configs/two_stage/two-stage.toml`` for Env A, ``two-stage-dynamic.toml`` for Env B):

- stage 1, attention matching with coordinates folded in: the Global layer with positions in
  the robot and task features (``use_position = true``), rewarded with eq. 4;
- stage 2, sequential seq2seq-like selection: the distance-aware Individual Selection
  (``selection_distance = true``, ``allow_stop = true``): each robot picks one task after
  another, scored against its current position (its start, then its last pick), and pays
  each leg;
- no Sequence layer (``sequencer = "none"``): a robot executes its tasks in the order it
  picked them, and training scores the eq.-4 reward on those pick-order routes.

What this reading cannot reproduce: whatever [11]'s encoder-decoder looks like beyond
"sequential, seq2seq-like"; here stage 2 is the same dot-product attention selector the
three-layer policy uses, so the comparison isolates the paper's claimed difference (space
mixed into matching, no separate sequencing), not a different network family.

What is its own: :mod:`learned.two_stage.plugin` (the ``two-stage`` solver and simulator policy:
the three-layer solver that refuses a checkpoint whose config is not a two-stage one) and its
configs; the networks, the trainer (``mrta train`` dispatches it to three-layer's) and the
checkpoint format are :mod:`learned.three_layer`'s. Nothing is imported here.
"""
