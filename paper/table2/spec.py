"""What Table 2 is: the paper's figures, how much a budget runs (:class:`Settings`), the four
instance sets and one row's runs (:class:`Method`)."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any, Mapping

#: (mean, std or None) per env, method and metric; N/A cells are absent.
PAPER: dict[str, dict[str, dict[str, tuple[float, float | None]]]] = {
    "A": {
        "three-layer": {"total": (263.5, 10.2), "return": (465.6, 11.6), "dis": (202.1, 10.7)},
        "sac-flat": {"total": (182.3, 20.3), "return": (357.0, 19.2), "dis": (174.7, 18.5)},
        "ga": {"total": (224.2, 0.2), "return": (412.4, 0.2), "dis": (188.2, 0.2)},
        "pso": {"total": (261.0, None), "return": (427.0, None), "dis": (166.0, None)},
        "auction": {"total": (212.0, None), "return": (399.0, None), "dis": (187.0, None)},
    },
    "B": {
        "three-layer": {"total": (484.7, 40.6), "return": (801.2, 36.1), "dis": (316.5, 39.2)},
        "auction": {"total": (417.0, None), "return": (722.0, None), "dis": (305.0, None)},
        "two-stage": {"total": (344.2, 34.6), "return": (783.6, 37.1), "dis": (439.4, 38.2)},
    },
}
#: Table 2's column names for our methods.
PAPER_NAMES = {
    "three-layer": "Our",
    "sac-flat": "SAC",
    "ga": "GA",
    "pso": "PSO",
    "auction": "Auction",
    "two-stage": "Two-Stage",
}
#: The baselines the calibration fitted (instances/README.md): env -> methods.
CALIBRATED = {"A": ("ga", "pso", "auction"), "B": ("auction",)}
METRICS = (("total", "total return"), ("return", "return"), ("dis", "dis cost"))


@dataclass(frozen=True)
class Settings:
    """How much of Table 2 a budget runs. Times are wall-clock limits per solve (per round in
    episodes); GA and PSO get a limit far above their need so they finish their iteration
    budgets (the calibration's condition)."""

    name: str
    #: first N instances of each set (None: all ten)
    instances: int | None = None
    static_limit: float = 10.0  # ortools, pyvrp
    quick_limit: float = 10.0  # auction, cbba, greedy, nco, learned: they finish far sooner
    meta_limit: float = 60.0  # ga, pso
    meta_seeds: tuple[int, ...] = (0, 1, 2)
    #: solver -> params overrides for GA / PSO ({}: the §5.3 defaults)
    meta_params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    round_limit: float = 1.0
    dynamic_policies: tuple[str, ...] = (
        "auction",
        "rolling:greedy",
        "rolling:auction",
        "rolling:cbba",
        "nco",
        "rolling:ortools",
        "rolling:pyvrp",
        "rolling:ga",
        "rolling:pso",
    )
    static_solvers: tuple[str, ...] = ("ga", "pso", "auction", "cbba", "greedy", "nco", "ortools", "pyvrp")
    exact: tuple[str, ...] = ("milp", "cpsat", "bnp")
    exact_limit: float = 60.0
    #: column-generation bound: seconds per instance and in all (0: only cached bounds)
    colgen_limit: float = 60.0
    colgen_budget: float = 1800.0
    #: paper-static / paper-dynamic rows from reports/full/results.sqlite
    reuse_full: bool = True
    #: family -> (n, m): evaluate on generated instances of these sizes (seeds 0..instances-1)
    #: instead of the committed sets (the tiny budget trains on small instances)
    sizes: Mapping[str, tuple[int, int]] = field(default_factory=dict)


PAPER_SETTINGS = Settings("paper")
TINY_SETTINGS = Settings(
    "tiny",
    instances=2,
    static_limit=0.3,
    quick_limit=2.0,
    meta_limit=5.0,
    meta_seeds=(0,),
    meta_params={"ga": {"generations": 20}, "pso": {"iterations": 20}},
    round_limit=0.1,
    dynamic_policies=("auction", "rolling:greedy"),
    static_solvers=("ga", "pso", "auction", "cbba", "greedy", "ortools", "pyvrp"),
    exact=("milp",),
    exact_limit=2.0,
    colgen_limit=2.0,
    colgen_budget=10.0,
    reuse_full=False,
)


def settings_for(budget: Any) -> Settings:
    """``budget``: a name ("tiny", or any other: the full table), a :class:`Settings`, or a
    budget of the experiment harness (:class:`paper.budget.Budget`: its name, and
    for ``tiny`` its instance sizes)."""
    if isinstance(budget, Settings):
        return budget
    name = budget if isinstance(budget, str) else getattr(budget, "name", None)
    if not isinstance(name, str) or not name:
        from mrta_opt.errors import InputError

        raise InputError("budget", f"expected a budget name, got {budget!r}")
    if name != "tiny":
        return Settings(name)
    sizes = {
        k: tuple(v) for k, v in dict(getattr(budget, "sizes", None) or {}).items() if k in {spec.name for spec in SETS}
    }
    return dataclasses.replace(TINY_SETTINGS, sizes=sizes)


@dataclass(frozen=True)
class SetSpec:
    name: str
    kind: str  # "static" | "dynamic"
    env: str  # "A" | "B": which Table 2 environment (and which training arms) it belongs to
    calibrated: bool  # the Table 2 family itself (else the arms run zero-shot)
    reused: bool  # rows from reports/full under the paper budget
    title: str


SETS = (
    SetSpec(
        "paper-table2",
        "static",
        "A",
        True,
        False,
        "paper-table2 (Env A, calibrated to Table 2: n 20, m 12, K 3, all robots at t = 0)",
    ),
    SetSpec(
        "paper-table2-dynamic",
        "dynamic",
        "B",
        True,
        False,
        "paper-table2-dynamic (Env B, calibrated: n 100, 15 robots arriving 2–3 per 30, at most 6 active)",
    ),
    SetSpec("paper-static", "static", "A", False, True, "paper-static (Env A shape: n 40, m 8, K 3)"),
    SetSpec(
        "paper-dynamic",
        "dynamic",
        "B",
        False,
        True,
        "paper-dynamic (Env B shape: n 50, 15 robots arriving 2–3 per 30, at most 6 active)",
    ),
)
LEARNED_ARMS = {"A": ("three-layer", "sac-flat", "two-stage"), "B": ("three-layer", "two-stage")}
#: The nco rows: the committed policy (not trained for Table 2).
NCO_NOTE = (
    "committed checkpoint learned/checkpoints/nco.pt, trained on paper-static, uniform, clustered, "
    "limited-robots (n 20–100)"
)
#: Extra params per learned arm (beside ``checkpoint``): the faithful decode is the default.
LEARNED_PARAMS: dict[str, dict[str, Any]] = {}


@dataclass(frozen=True)
class Method:
    """One row's runs: a registered solver / policy with fixed params, time limit and seeds."""

    label: str
    solver: str
    params: Mapping[str, Any]
    time_limit: float
    seeds: tuple[int, ...]
    group: str  # "baseline" | "learned" | "exact"
    source: str = "own"  # "own" (this table's store) | "full" (reports/full)
    note: str = ""


def canon(params: Mapping[str, Any] | None) -> str:
    return json.dumps(dict(params or {}), sort_keys=True, separators=(",", ":"))
