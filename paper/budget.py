"""Named budgets of the paper's experiments: how many training seeds per arm, episodes per run,
curve points and held-out instances. ``tiny`` runs every experiment end to end in CI (small
networks, small instances, a handful of episodes); ``full`` is what this repository's 2-core
machine affords in about an hour (see reports/paper/README.md for the measured throughput it
was sized from); ``paper`` is the paper's own budget (Table 1: 1000 episodes), documented and
never run here.

A budget is a frozen dataclass; :func:`get` returns one by name and ``replace`` changes a field
(e.g. ``runs_dir``, where the training runs live).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping

from mrta_opt.errors import InputError

#: Experiments that train (the training queue's order: Table 2's arms first, Env B last).
EXPERIMENTS = ("table2-A", "table2-B", "fig6", "fig7", "fig9", "fig10", "fig8", "fig10-B")


@dataclass(frozen=True)
class Budget:
    name: str
    #: Training seeds of every arm (>= 3 for ``full``).
    seeds: tuple[int, ...]
    #: Episodes of a from-scratch run, per experiment (missing: ``default_episodes``).
    episodes: Mapping[str, int] = field(default_factory=dict)
    default_episodes: int = 100
    #: Fig. 10 few-shot fine-tuning: episodes on the target, started from the source checkpoint.
    finetune_episodes: int = 50
    #: Held-out evaluations per run (the curve): every ``episodes // curve_points`` episodes,
    #: plus episode 0 (the untrained or, for fine-tuning, the source networks).
    curve_points: int = 5
    #: Whether every run's curve starts with an episode-0 point (Fig. 10's runs always do: the
    #: untrained reference and the zero-shot value); tiny leaves it out elsewhere to save time.
    zero_point: bool = True
    #: Held-out instances (seeds 0..N-1 of the family; training uses seeds >= 1e6).
    eval_instances: int = 5
    eval_instances_dynamic: int = 3
    #: family -> (n, m): sizes of training and held-out instances where not the family's own.
    sizes: Mapping[str, tuple[int, int]] = field(default_factory=dict)
    #: TrainConfig fields set on every run (tiny: small networks and buffers).
    overrides: Mapping[str, Any] = field(default_factory=dict)
    #: Time limit (s) of the exact solver giving Fig. 6's optimum line, per instance.
    optimum_time_limit: float = 60.0
    #: Where the training runs live: ``<runs_dir>/<experiment>/<arm>/seed<k>/``; every budget its
    #: own (a tiny run resumed by the full budget failed: "written with a different config").
    runs_dir: str = "runs/paper"
    #: The report folder ``-o`` defaults to (only ``full`` writes the committed reports/paper).
    report_dir: str = "reports/paper"
    #: Shown in the report: what the budget is for.
    note: str = ""
    #: A smoke budget tests the pipeline: claims.md prints its verdicts as "smoke: …", not results.
    smoke: bool = False

    def episodes_of(self, experiment: str) -> int:
        return int(self.episodes.get(experiment, self.default_episodes))

    def eval_every(self, episodes: int) -> int:
        return max(1, episodes // max(1, self.curve_points))

    def replace(self, **changes: Any) -> Budget:
        return dataclasses.replace(self, **changes)

    def describe(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["seeds"] = list(self.seeds)
        d["episodes"] = {e: self.episodes_of(e) for e in EXPERIMENTS}
        d["sizes"] = {k: list(v) for k, v in self.sizes.items()}
        return d


#: CI: every experiment end to end in well under two minutes on 2 cores.
TINY = Budget(
    name="tiny",
    seeds=(0, 1),
    default_episodes=3,
    finetune_episodes=2,
    curve_points=1,
    zero_point=False,
    eval_instances=1,
    eval_instances_dynamic=1,
    sizes={
        "paper-table2": (6, 3),
        "paper-table2-dynamic": (6, 3),
        "paper-table2-tied": (6, 3),
        "paper-idealized": (10, 5),
        "limited-robots": (8, 2),
        "paper-static": (8, 3),
        "paper-dynamic": (6, 3),
    },
    overrides={"hidden": 8, "batch_size": 2, "buffer_size": 16, "selection_buffer_size": 64, "updates_per_episode": 1},
    optimum_time_limit=5.0,
    runs_dir="runs/paper-tiny",
    report_dir="runs/paper-tiny/report",
    smoke=True,
    note="CI smoke budget: 3 episodes, 2 seeds, 1 held-out instance, tiny networks and instances; "
    "numbers mean nothing, the pipeline is what is tested",
)

#: What 2 shared cores afforded between 10:28 and 12:15 UTC with --jobs 2, in four passes of one
#: queue. Pass 1 was sized from throughput measured with the batched trainer (envs_per_step =
#: 8): one run beside a load of about 4 made Env A 1.8-2.1 episodes/s, Env B 0.5 (paper-dynamic)
#: and 0.26 (paper-table2-dynamic); two runs at once (10:28-10:36) made Env A 1.1-1.35 each, so
#: the first sizing was cut (10:37) to Env A 200-300 episodes, Env B 30-40, fine-tuning 100.
#: Pass 1 then ran faster than that (the load fell and the simulator got faster), so pass 2
#: (10:58) extended, by resuming the finished runs (exactly as one longer run), Table 2's arms
#: and Fig. 6, 7 and 9 to twice their episodes, and pass 3 (11:20) Table 2's Env A arms and
#: Fig. 6 to the paper's 1000 episodes, Env B's (table2-B, Fig. 8) to 100-120. Fig. 7's 600
#: episodes let its "drop after ~400 epochs" be looked for. Pass 4 (12:00) extended Fig. 10's
#: source and from-scratch runs to 400 and, from the extended sources, redid its fine-tuning
#: runs with 200 episodes. Env B episodes have 10-30 allocation rounds each.
FULL = Budget(
    name="full",
    seeds=(0, 1, 2),
    episodes={"table2-A": 1000, "table2-B": 100, "fig6": 1000, "fig7": 600, "fig9": 500, "fig10": 400, "fig8": 120},
    default_episodes=250,
    finetune_episodes=200,
    curve_points=10,
    eval_instances=10,
    eval_instances_dynamic=5,
    optimum_time_limit=60.0,
    note="what 2 shared cores afforded in about 105 minutes (--jobs 2): Table 2's Env A arms and Fig. 6 the "
    "paper's 1000 episodes, Fig. 7 600, Fig. 9 500, Fig. 10 400 (fine-tuning 200), Env B 100-120 per run",
)

#: The paper's budget (Table 1: 1000 episodes; seeds not stated). Not run here.
PAPER = Budget(
    name="paper",
    seeds=(0, 1, 2, 3, 4),
    default_episodes=1000,
    finetune_episodes=300,
    curve_points=20,
    eval_instances=10,
    eval_instances_dynamic=10,
    optimum_time_limit=600.0,
    runs_dir="runs/paper-paper",
    report_dir="runs/paper-paper/report",
    note="the paper's Table 1 (1000 episodes); documented, not run on this machine",
)

#: Issue 21's Env B at the paper's 1000 episodes: Table 2's Env B arms and Fig. 8's (run with
#: ``--only table2,fig8 --arms table2-B,fig8``) and Fig. 10 in Env B (``--only fig10-B``, fine-tuning
#: 300 episodes); the rest as ``full``. Its own runs and report
#: folders, so the committed ``full`` report is not mixed with it.
ENVB = FULL.replace(
    name="envb",
    episodes={**FULL.episodes, "table2-B": 1000, "fig8": 1000, "fig10-B": 1000},
    finetune_episodes=300,
    runs_dir="runs/paper-envb",
    report_dir="reports/paper-envb",
    note="Env B at the paper's 1000 episodes (Table 2's Env B arms, Fig. 8), 3 seeds, 5 held-out episodes; "
    "resumable, trained in the background on 2 shared cores",
)

BUDGETS = {b.name: b for b in (TINY, FULL, ENVB, PAPER)}


def get(name: str) -> Budget:
    if name not in BUDGETS:
        raise InputError("--budget", f"unknown budget {name!r} (known: {', '.join(BUDGETS)})")
    return BUDGETS[name]
