"""The classical Sequence layer (learned.three_layer.sequencing.InsertionSequencer) measures legs by the
instance's rounding rule, through mrta_opt.routes."""

from types import SimpleNamespace

import numpy as np

from learned.three_layer.policy import ThreeLayerPolicy
from learned.three_layer.sequence.held_karp import path_length
from learned.three_layer.sequencing import InsertionSequencer

START = np.array([3.0, 4.0])
#: Four tasks whose cheapest-insertion order differs between Euclidean and nint legs.
TASKS = np.array([[0.25, 3.99], [1.9, 5.06], [0.14, -0.23], [1.77, 4.08]])


def test_nint_rounding_changes_the_order_to_the_shorter_nint_path():
    seq = InsertionSequencer()
    plain, nint = seq.order(START, TASKS), seq.order(START, TASKS, rounding="nint")
    assert plain == [1, 3, 0, 2] and nint == [3, 1, 0, 2]
    assert path_length(START, TASKS, nint, rounding="nint") == 8.0
    assert path_length(START, TASKS, plain, rounding="nint") == 9.0  # what ignoring nint cost


def test_the_policy_hands_the_instance_rounding_to_the_sequencer():
    policy = SimpleNamespace(sequencer=InsertionSequencer())
    tasks = [4, 5, 6, 7]  # indices into a larger task table
    xy = np.vstack([np.zeros((4, 2)), TASKS])
    assert ThreeLayerPolicy.order(policy, START, xy, tasks, "greedy", "nint") == [7, 5, 4, 6]
    assert ThreeLayerPolicy.order(policy, START, xy, tasks, "greedy") == [5, 7, 4, 6]
