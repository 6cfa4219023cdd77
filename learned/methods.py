"""The registry of learned methods: for each, its config type, its trainer (``mrta train``'s
entry point, :func:`learned.kit.loop.cli` for a method on the kit's loop), its loop class, the
solvers and simulator policies it ships, the configs in ``learned/configs/`` that train it,
and a tiny config the method contract test trains (tests/learned/test_method_contract.py:
a few episodes, an exact resume, the solver contract on the checkpoint).

Everything is named as ``"module:attribute"`` and imported only when asked for
(:func:`load`), so reading the registry needs no torch. The solver and policy names are those
of the ``mrta_opt.solvers`` / ``mrta_opt.policies`` entry points (pyproject.toml); a method's
trainer is the ``mrta_opt.trainers`` entry point of the same name, where it has one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import import_module
from typing import Any, Mapping

#: Network, buffer and instance sizes small enough for a test (the three-layer family).
TINY_EPISODES = {
    "episodes": 6,
    "n_tasks": [8, 10],
    "n_robots": [3, 4],
    "batch_size": 4,
    "buffer_size": 20,
    "selection_buffer_size": 200,
    "updates_per_episode": 2,
    "hidden": 16,
    "eval_every": 3,
    "eval_instances": 1,
    "checkpoint_every": 3,
    "envs_per_step": 2,
}


@dataclass(frozen=True)
class Method:
    """One learned method (see the module)."""

    name: str
    #: its training config class (``learned.kit.config.ConfigBase``)
    config: str
    #: ``mrta train``'s function for its configs: ``(*, config, out, resume, steps, seed,
    #: progress, command, overrides, guard) -> summary line | (line, exit status)``
    trainer: str
    #: its :class:`learned.kit.loop.Loop` subclass (None: the method keeps its own loop)
    loop: str | None
    #: the solvers and simulator policies that run its checkpoints (registry names)
    solvers: tuple[str, ...] = ()
    policies: tuple[str, ...] = ()
    #: the configs in learned/configs/ that train it (stems)
    configs: tuple[str, ...] = ()
    #: a tiny config (TOML fields) for the contract test, the config field that counts its
    #: episodes (or steps), and where the contract test interrupts it
    tiny: Mapping[str, Any] = field(default_factory=dict)
    total_field: str = "episodes"
    split: int = 3
    #: the metrics file, and the held-out evaluations' (both keyed by the ``total_field`` unit)
    metrics: str = "metrics.csv"
    evals: str = "eval.csv"
    #: what it is, in one line
    description: str = ""


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method(
            "three-layer",
            "learned.three_layer.config:TrainConfig",
            "learned.three_layer.train:cli_train",
            "learned.three_layer.train:ThreeLayerLoop",
            solvers=("three-layer", "three-layer+ls", "three-layer-distance"),
            policies=("three-layer", "three-layer-distance"),
            configs=(
                "paper-static",
                "paper-dynamic",
                "paper-static-distance",
                "paper-dynamic-distance",
                "paper-static-spatial",
                "paper-static-unscaled",
                "reading-paper",
                "reading-strongest",
                "reading-multi-round",
                "reading-tied",
                "reading-per-instance",
                "reading-tied-strongest",
            ),
            tiny=TINY_EPISODES,
            description="the paper's three layers: Global Allocation, Individual Selection (SAC), Sequence",
        ),
        Method(
            "two-stage",
            "learned.three_layer.config:TrainConfig",
            "learned.three_layer.train:cli_train",
            "learned.three_layer.train:ThreeLayerLoop",
            solvers=("two-stage",),
            policies=("two-stage",),
            configs=("two-stage", "two-stage-dynamic"),
            tiny={
                **TINY_EPISODES,
                "global_reward": "eq4",
                "use_position": True,
                "allow_stop": True,
                "selection_distance": True,
                "sequencer": "none",
            },
            description="a configuration of the three-layer machinery (learned.two_stage): the paper's §5.3 (5)",
        ),
        Method(
            "sac-flat",
            "learned.sac_flat.sac:FlatConfig",
            "learned.sac_flat.train:cli_train",
            "learned.sac_flat.train:SacFlatLoop",
            solvers=("sac-flat",),
            policies=("sac-flat",),
            configs=("sac-flat", "sac-flat-dynamic"),
            tiny={**TINY_EPISODES, "method": "sac-flat", "n_max": 16, "m_max": 5},
            description="flat discrete SAC, one state vector and M + 1 actions per task: the paper's §5.3 (3)",
        ),
        Method(
            "sequence",
            "learned.three_layer.sequence.train:SequenceConfig",
            "learned.three_layer.sequence.train:cli_train",
            "learned.three_layer.sequence.train:SequenceLoop",
            configs=("sequence", "sequence-finetune"),
            tiny={
                "method": "sequence",
                "network": {"hidden": 16, "critic_process": 1},
                "steps": 6,
                "batch": 8,
                "n_min": 2,
                "n_max": 6,
                "log_every": 1,
                "val_every": 2,
                "val_instances": 4,
                "checkpoint_every": 2,
            },
            total_field="steps",
            split=2,
            metrics="scalars.csv",
            description="the Sequence layer's pointer network (REINFORCE); the three-layer solvers' sequencer",
        ),
        Method(
            "nco",
            "learned.nco.config:NcoConfig",
            "learned.nco.train:cli_train",
            "learned.nco.train:NcoLoop",
            solvers=("nco", "nco+ls"),
            policies=("nco",),
            configs=("nco", "nco-stage1", "nco-clone", "nco-finetune"),
            tiny={
                "method": "nco",
                "dim": 16,
                "layers": 1,
                "heads": 2,
                "ff": 32,
                "n_tasks": [6, 9],
                "n_robots": [2, 3],
                "batch_cells": 1024,
                "max_batch": 4,
                "rollouts": 4,
                "steps": 4,
                "eval_every": 2,
                "checkpoint_every": 1,
                "validation_seeds": 1,
                "validation_pyvrp_iterations": 10,
            },
            total_field="steps",
            split=2,
            evals="validation.csv",
            description="neural construction: attention encoder, robot x task pointer decoder, POMO",
        ),
    )
}


def load(target: str) -> Any:
    """The object ``"module:attribute"`` names (imports the module)."""
    module, _, attr = target.partition(":")
    return getattr(import_module(module), attr)


def method_of_solver(name: str) -> Method | None:
    """The method whose checkpoints a registered solver (or policy) runs, if it is a learned one."""
    return next((m for m in METHODS.values() if name in m.solvers or name in m.policies), None)
