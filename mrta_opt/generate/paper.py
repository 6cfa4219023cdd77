"""The paper's scenarios (§5): Env A (``paper-static``), the small idealized scenario
(``paper-idealized``), the robot-limited scenario (``limited-robots``) and Env B
(``paper-dynamic``), plus Env A and B calibrated to Table 2 (``paper-table2``,
``paper-table2-dynamic``). The paper publishes no instances, so these follow its text; every
choice the text leaves open is named here.

Shared shape: 20 x 20 map (Table 1), speed 1, open routes, distance_cost 1. Tasks mostly need
one resource type (a dominant demand of 3–6 units, 0–2 of the others) and robots are rich in
one type (robot i in resource ``i mod K``), so matching attributes matters — the effect the
paper's Global Allocation layer targets. Rewards are ``U(low, high) + 0.8 * sum(demand)``
(mean about 12), activation costs a few units: a typical 4–6 unit leg is well below a task's
reward, so most tasks pay for themselves but remote cheap ones do not.

Measured on the committed sets (PyVRP, 2–3 s, static view; instances/README.md): a good plan
serves 0.85 of the tasks in paper-static, 1.00 in paper-idealized, 0.42 in limited-robots and
0.96 in paper-dynamic (using 85 % of its robots).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrta_opt.errors import InputError
from mrta_opt.generate.common import MAP_SIZE, build, dominant_demand, positions, scaled_capacity, specialist_weights
from mrta_opt.generate.options import nonneg, ordered, positive


@dataclass(frozen=True)
class StaticOptions:
    #: Fleet capacity per resource as a fraction of total demand.
    supply: float = 0.9
    reward_low: float = 4.0
    reward_high: float = 10.0
    reward_per_unit: float = 0.8
    activation_low: float = 3.0
    activation_high: float = 8.0
    #: Capacity weight of a robot's rich resource relative to its others (0.5–1.0).
    rich: float = 2.5

    def __post_init__(self) -> None:
        positive(self, "supply", "rich")
        nonneg(self, "reward_low", "reward_high", "reward_per_unit", "activation_low", "activation_high")
        ordered(self, ("reward_low", "reward_high"), ("activation_low", "activation_high"))


def _heterogeneous(rng, name, n, m, k, o: StaticOptions, **extra):
    demand, _ = dominant_demand(rng, n, k)
    reward = rng.uniform(o.reward_low, o.reward_high, size=n) + o.reward_per_unit * demand.sum(1)
    cap = scaled_capacity(specialist_weights(rng, m, k, rich=o.rich), demand, o.supply)
    return build(
        name,
        robot_pos=positions(rng, m),
        capacity=cap,
        activation_cost=rng.uniform(o.activation_low, o.activation_high, size=m),
        task_pos=positions(rng, n),
        demand=demand,
        reward=reward,
        **extra,
    )


def paper_static(rng, name, n, m, k, o: StaticOptions):
    """Env A (§5.3): all robots present at t = 0; heterogeneous fleet, fleet capacity 0.9 of
    total demand. Suggested sizes n = 30–50, m = 8–10 (default 40 / 8)."""
    return _heterogeneous(rng, name, n, m, k, o)


@dataclass(frozen=True)
class LimitedOptions(StaticOptions):
    #: Task-abundant: the fleet holds about a third of the total demand.
    supply: float = 0.35
    #: A wider reward spread, so choosing which tasks to serve matters.
    reward_low: float = 2.0
    reward_high: float = 14.0


def limited_robots(rng, name, n, m, k, o: LimitedOptions):
    """§5.1 (1) "Limited number of robots": 6 robots, 50 tasks whose total demand is about
    three times the fleet's capacity; the question is which tasks to serve."""
    return _heterogeneous(rng, name, n, m, k, o)


@dataclass(frozen=True)
class DynamicOptions(StaticOptions):
    #: Enough robots overall; a good policy deploys fewer of them.
    supply: float = 1.3
    #: Deploying a robot costs more than in Env A, so the number of robots matters (Fig. 8).
    activation_low: float = 8.0
    activation_high: float = 14.0
    #: Time between robot groups and the group sizes (paper: 2–3 robots every 30 steps).
    interval: float = 30.0
    group_min: int = 2
    group_max: int = 3
    #: Episode horizon (0: max(300, last arrival + 150)).
    horizon: float = 0.0
    #: Robots active at once (the paper's M); 0 means no limit.
    max_active: int = 6
    service_time: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        positive(self, "interval", "group_min", "group_max")
        nonneg(self, "horizon", "max_active", "service_time")
        if self.group_max < self.group_min:
            raise InputError("options.group_max", f"expected >= group_min ({self.group_min})")


def _arrivals(rng, n, m, o: DynamicOptions) -> dict:
    """Groups of ``group_min``–``group_max`` robots every ``interval`` (first group at t = 0)."""
    sizes: list[int] = []
    while sum(sizes) < m:
        sizes.append(int(rng.integers(o.group_min, o.group_max + 1)))
    arrival = np.repeat(np.arange(len(sizes)) * o.interval, sizes)[:m]
    horizon = o.horizon or max(300.0, float(arrival[-1]) + 150.0)
    if horizon < arrival[-1]:
        raise InputError("options.horizon", f"{horizon} is before the last robot arrives ({arrival[-1]})")
    return dict(
        arrival_time=arrival,
        horizon=horizon,
        max_active_robots=o.max_active or None,
        service_time=np.full(n, o.service_time),
    )


def paper_dynamic(rng, name, n, m, k, o: DynamicOptions):
    """Env B / §5.1 (2) "Limited number of tasks": 50 tasks released at t = 0; robots enter the
    standby queue in groups of 2–3 every 30 time units (first group at t = 0) and at most
    ``max_active`` (6) work at once. Robot order is arrival order."""
    return _heterogeneous(rng, name, n, m, k, o, **_arrivals(rng, n, m, o))


# ------------------------------------------------------------------ Table 2 calibration
# The knobs below were chosen by scripts/calibrate_table2.py so that the project's GA, PSO
# and auction (their §5.3 defaults, untouched) land near the paper's Table 2 figures; the
# search and its residuals are in instances/README.md ("paper-table2").


@dataclass(frozen=True)
class _ScaleKnobs:
    """The knobs paper-static keeps fixed: the cost of a unit of distance and the demand shape
    (each task needs ``dominant_low``–``dominant_high`` units of one resource and
    0–``off_high`` of each other one)."""

    distance_cost: float = 1.0
    dominant_low: int = 3
    dominant_high: int = 6
    off_high: int = 2

    def _check_knobs(self) -> None:
        nonneg(self, "distance_cost", "off_high")
        positive(self, "dominant_low")
        ordered(self, ("dominant_low", "dominant_high"))


@dataclass(frozen=True)
class Table2Options(StaticOptions, _ScaleKnobs):
    """paper-static's knobs x 2.5 on every reward and cost (distance included), 20 tasks,
    12 robots: GA, PSO and auction within 7.7 % of Table 2's return and dis cost (seeds 0–9)."""

    supply: float = 0.9
    reward_low: float = 10.0
    reward_high: float = 25.0
    reward_per_unit: float = 2.0
    activation_low: float = 7.5
    activation_high: float = 20.0
    rich: float = 2.5
    distance_cost: float = 2.5

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_knobs()


@dataclass(frozen=True)
class Table2DynamicOptions(DynamicOptions, _ScaleKnobs):
    """Env A's ratios of reward, activation and distance cost (in a unit 0.7 / 2.5 of Env
    A's), paper-dynamic's arrivals, 100 tasks, 15 robots, fleet capacity 1.1 of the demand:
    the online auction within 1 % of Table 2's return and dis cost (seeds 0–9)."""

    supply: float = 1.1
    reward_low: float = 2.8
    reward_high: float = 7.0
    reward_per_unit: float = 0.56
    activation_low: float = 2.1
    activation_high: float = 5.6
    rich: float = 2.5
    distance_cost: float = 0.7

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_knobs()


def _calibrated(rng, name, n, m, k, o, **extra):
    """:func:`_heterogeneous` with the demand shape and the distance cost as knobs."""
    demand, _ = dominant_demand(rng, n, k, high=(o.dominant_low, o.dominant_high), low=(0, o.off_high))
    reward = rng.uniform(o.reward_low, o.reward_high, size=n) + o.reward_per_unit * demand.sum(1)
    cap = scaled_capacity(specialist_weights(rng, m, k, rich=o.rich), demand, o.supply)
    return build(
        name,
        robot_pos=positions(rng, m),
        capacity=cap,
        activation_cost=rng.uniform(o.activation_low, o.activation_high, size=m),
        task_pos=positions(rng, n),
        demand=demand,
        reward=reward,
        distance_cost=o.distance_cost,
        **extra,
    )


def paper_table2(rng, name, n, m, k, o: Table2Options):
    """Env A calibrated to Table 2: paper-static's shape (all robots at t = 0, specialist
    fleet, dominant demands, 20 x 20 map) with its scales and sizes set so that GA, PSO and
    auction at their §5.3 settings land near the paper's return and dis cost."""
    return _calibrated(rng, name, n, m, k, o)


@dataclass(frozen=True)
class TiedOptions(Table2Options):
    """paper-table2 with task type tied to location (issue 21: the one reading of the paper's
    scenario under which a distance-blind allocation can come near the optimum): the map's
    K regions are discs of radius ``spread`` around K centres evenly spaced on a circle of
    radius ``ring`` about the map centre; a task of type k lies in region k, and a robot rich in
    resource k (robot i is rich in ``i mod K``) starts there too. Scales, demands, capacities
    and rewards are paper-table2's."""

    ring: float = 6.0
    spread: float = 2.5

    def __post_init__(self) -> None:
        super().__post_init__()
        positive(self, "ring", "spread")
        if self.ring + self.spread > MAP_SIZE / 2:
            raise InputError(
                "options.ring",
                f"ring + spread must stay on the {MAP_SIZE:g} x {MAP_SIZE:g} map "
                f"(at most {MAP_SIZE / 2:g}), got {self.ring:g} + {self.spread:g}",
            )


def _region_points(rng, kinds: np.ndarray, k: int, o: TiedOptions) -> np.ndarray:
    """Uniform points in the disc of each row's region (``kinds [count]`` in 0..K-1)."""
    angle = 2 * np.pi * np.arange(k) / k
    centres = MAP_SIZE / 2 + o.ring * np.stack([np.cos(angle), np.sin(angle)], 1)
    r = o.spread * np.sqrt(rng.uniform(0.0, 1.0, size=len(kinds)))
    t = rng.uniform(0.0, 2 * np.pi, size=len(kinds))
    return centres[kinds] + np.stack([r * np.cos(t), r * np.sin(t)], 1)


def paper_table2_tied(rng, name, n, m, k, o: TiedOptions):
    """paper-table2 with location tied to type (:class:`TiedOptions`): tasks of type k and the
    robots rich in resource k share region k, so matching attributes is also matching places."""
    demand, kind = dominant_demand(rng, n, k, high=(o.dominant_low, o.dominant_high), low=(0, o.off_high))
    reward = rng.uniform(o.reward_low, o.reward_high, size=n) + o.reward_per_unit * demand.sum(1)
    cap = scaled_capacity(specialist_weights(rng, m, k, rich=o.rich), demand, o.supply)
    return build(
        name,
        robot_pos=_region_points(rng, np.arange(m) % k, k, o),
        capacity=cap,
        activation_cost=rng.uniform(o.activation_low, o.activation_high, size=m),
        task_pos=_region_points(rng, kind, k, o),
        demand=demand,
        reward=reward,
        distance_cost=o.distance_cost,
    )


def paper_table2_dynamic(rng, name, n, m, k, o: Table2DynamicOptions):
    """Env B calibrated to Table 2: paper-dynamic's arrivals (groups every ``interval``, at
    most ``max_active`` at once) with its scales and sizes set so that the online auction
    lands near the paper's return and dis cost."""
    return _calibrated(rng, name, n, m, k, o, **_arrivals(rng, n, m, o))


@dataclass(frozen=True)
class IdealizedOptions:
    specialist_reward_low: float = 20.0
    specialist_reward_high: float = 28.0
    #: General tasks pay more: the lure that drains a greedy specialist (§5.1, Fig. 6).
    general_reward_low: float = 32.0
    general_reward_high: float = 40.0
    #: Spare units a specialist has in its non-rich resources: enough for about one general
    #: task, which then leaves one of its own tasks without room.
    slack: float = 4.0

    def __post_init__(self) -> None:
        nonneg(
            self,
            "specialist_reward_low",
            "specialist_reward_high",
            "general_reward_low",
            "general_reward_high",
            "slack",
        )
        ordered(
            self, ("specialist_reward_low", "specialist_reward_high"), ("general_reward_low", "general_reward_high")
        )


def idealized_with_witness(rng, name, n, m, k, o: IdealizedOptions):
    """(the paper-idealized instance, its constructed full-service plan as index routes)."""
    if m != k + 1:
        raise InputError("m", f"paper-idealized needs m = k + 1 (k specialists + 1 generalist), got m={m}, k={k}")
    if n < m:
        raise InputError("n", f"paper-idealized needs at least one task per robot (n >= {m}), got {n}")
    n_general = n // m
    owner = np.concatenate([np.arange(n - n_general) % k, np.full(n_general, k)])  # robot of each task
    demand = rng.integers(0, 2, size=(n, k)).astype(float)  # specialist tasks: 0–1 off-type
    spec = owner < k
    demand[np.flatnonzero(spec), owner[spec]] = rng.integers(4, 8, size=int(spec.sum()))
    demand[~spec] = rng.integers(3, 6, size=(n_general, k))  # broadly high demands
    reward = np.where(
        spec,
        rng.uniform(o.specialist_reward_low, o.specialist_reward_high, size=n),
        rng.uniform(o.general_reward_low, o.general_reward_high, size=n),
    )
    cap = np.stack([demand[owner == i].sum(0) for i in range(m)])  # exactly covers the witness
    for i in range(k):
        off = np.arange(k) != i
        cap[i, off] += o.slack
    act = np.concatenate([rng.uniform(3.0, 6.0, size=k), rng.uniform(5.0, 8.0, size=1)])
    order = rng.permutation(n)  # task ids must not reveal the partition
    inst = build(
        name,
        robot_pos=positions(rng, m),
        capacity=cap,
        activation_cost=act,
        task_pos=positions(rng, n),
        demand=demand[order],
        reward=reward[order],
    )
    witness = [[int(j) for j in np.flatnonzero(owner[order] == i)] for i in range(m)]
    return inst, witness


def paper_idealized(rng, name, n, m, k, o: IdealizedOptions):
    """§5.1 idealized scenario: 5 robots, 20 tasks, K = 4 resources. K = 4 because the text has
    4 specialists "each rich in one resource type", i.e. one type per specialist, plus one
    generalist for the "broadly high" tasks. Constructed so that serving every task is
    feasible: tasks are first partitioned (n // 5 general tasks to the generalist, the rest
    round-robin to specialists by type), then capacities set to the partition's summed demand
    (plus ``slack`` in a specialist's off-type resources). Rewards (20–28, general tasks 32–40)
    exceed typical insertion detours (< 15 on a 20 x 20 map), so serving all is meant to be
    optimal: PyVRP (2 s) served all 20 tasks on seeds 0–9; with rewards 15–22 it left one
    task on 2 of 10 seeds. Not proven optimal per instance.
    :func:`mrta_opt.generate.idealized_witness` returns the constructed full-service plan."""
    return idealized_with_witness(rng, name, n, m, k, o)[0]


# ------------------------------------------------------------ Fig. 10 target scenarios
# §5.2: "for the new task set, each task's resource demand and position are adjusted; for new
# robots, their appearance frequency and carried resources are modified". Env A has no
# arrivals, so its robots' change is their resources only; the Env B targets
# (paper-dynamic-new-*) also change the robots' appearance frequency (paper/generalization.py).


@dataclass(frozen=True)
class _TaskShift:
    """The Fig. 10 task replacement's knobs: each task's dominant demand is
    ``dominant_low``–``dominant_high`` units (paper-static: 3–6) and ``0``–``off_high`` of each
    other resource (2), at positions in ``clusters`` Gaussian clusters of standard deviation
    ``spread`` (0 clusters: uniform, as the source)."""

    dominant_low: int = 3
    dominant_high: int = 6
    off_high: int = 2
    clusters: int = 0
    spread: float = 2.5

    def _check_shift(self) -> None:
        nonneg(self, "off_high", "clusters", "spread")
        positive(self, "dominant_low")
        ordered(self, ("dominant_low", "dominant_high"))


@dataclass(frozen=True)
class ShiftOptions(_TaskShift, StaticOptions):
    """paper-static (the source scenario) with its tasks and/or its robots replaced.

    Tasks: :class:`_TaskShift`. Robots: the capacity weight of a robot's rich resource is
    ``rich`` (paper-static: 2.5, specialists; 1.0: balanced generalists) and the fleet holds
    ``supply`` of the demand."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_shift()


#: Fig. 10 "replaced tasks": larger dominant demands (4–8, up to 3 units off-type), clustered.
NEW_TASKS = dict(dominant_low=4, dominant_high=8, off_high=3, clusters=4)
#: Fig. 10 "replaced robots": balanced generalists (rich 1.0) holding 0.75 of the demand.
NEW_ROBOTS = dict(rich=1.0, supply=0.75)


@dataclass(frozen=True)
class NewTasksOptions(ShiftOptions):
    dominant_low: int = NEW_TASKS["dominant_low"]
    dominant_high: int = NEW_TASKS["dominant_high"]
    off_high: int = NEW_TASKS["off_high"]
    clusters: int = NEW_TASKS["clusters"]


@dataclass(frozen=True)
class NewRobotsOptions(ShiftOptions):
    rich: float = NEW_ROBOTS["rich"]
    supply: float = NEW_ROBOTS["supply"]


@dataclass(frozen=True)
class NewBothOptions(NewTasksOptions):
    rich: float = NEW_ROBOTS["rich"]
    supply: float = NEW_ROBOTS["supply"]


#: Fig. 10 in Env B, "replaced robots": the new robots' resources as NEW_ROBOTS and their
#: appearance frequency doubled (a group every 15 time units instead of 30).
NEW_ARRIVALS = dict(interval=15.0)


@dataclass(frozen=True)
class DynamicShiftOptions(_TaskShift, DynamicOptions):
    """paper-dynamic (Env B's source scenario) with its tasks and/or robots replaced, as
    :class:`ShiftOptions` does for paper-static; the robots' change also includes their
    appearance frequency (``interval``, paper-dynamic: 30), as §5.2 describes."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_shift()


@dataclass(frozen=True)
class DynamicNewTasksOptions(DynamicShiftOptions):
    dominant_low: int = NEW_TASKS["dominant_low"]
    dominant_high: int = NEW_TASKS["dominant_high"]
    off_high: int = NEW_TASKS["off_high"]
    clusters: int = NEW_TASKS["clusters"]


@dataclass(frozen=True)
class DynamicNewRobotsOptions(DynamicShiftOptions):
    rich: float = NEW_ROBOTS["rich"]
    supply: float = DynamicOptions.supply * NEW_ROBOTS["supply"] / StaticOptions.supply
    interval: float = NEW_ARRIVALS["interval"]


@dataclass(frozen=True)
class DynamicNewBothOptions(DynamicNewTasksOptions):
    rich: float = NEW_ROBOTS["rich"]
    supply: float = DynamicOptions.supply * NEW_ROBOTS["supply"] / StaticOptions.supply
    interval: float = NEW_ARRIVALS["interval"]


def _shifted_tasks(rng, n, k, o):
    """Demands, rewards and positions of the Fig. 10 task replacement (``o``: a shift options)."""
    demand, _ = dominant_demand(rng, n, k, high=(o.dominant_low, o.dominant_high), low=(0, o.off_high))
    reward = rng.uniform(o.reward_low, o.reward_high, size=n) + o.reward_per_unit * demand.sum(1)
    return demand, reward


def _shifted_positions(rng, n, o):
    if not o.clusters:
        return positions(rng, n)
    centres = rng.uniform(2.0, MAP_SIZE - 2.0, size=(o.clusters, 2))
    return np.clip(centres[rng.integers(0, o.clusters, size=n)] + rng.normal(0.0, o.spread, size=(n, 2)), 0.0, MAP_SIZE)


def paper_dynamic_shifted(rng, name, n, m, k, o: DynamicShiftOptions):
    """paper-dynamic with the Fig. 10 replacements its options name (:class:`DynamicShiftOptions`)."""
    demand, reward = _shifted_tasks(rng, n, k, o)
    cap = scaled_capacity(specialist_weights(rng, m, k, rich=o.rich), demand, o.supply)
    robot_pos = positions(rng, m)
    task_pos = _shifted_positions(rng, n, o)
    return build(
        name,
        robot_pos=robot_pos,
        capacity=cap,
        activation_cost=rng.uniform(o.activation_low, o.activation_high, size=m),
        task_pos=task_pos,
        demand=demand,
        reward=reward,
        **_arrivals(rng, n, m, o),
    )


def paper_static_shifted(rng, name, n, m, k, o: ShiftOptions):
    """paper-static with the Fig. 10 replacements its options name (see :class:`ShiftOptions`)."""
    demand, reward = _shifted_tasks(rng, n, k, o)
    cap = scaled_capacity(specialist_weights(rng, m, k, rich=o.rich), demand, o.supply)
    robot_pos = positions(rng, m)
    task_pos = _shifted_positions(rng, n, o)
    return build(
        name,
        robot_pos=robot_pos,
        capacity=cap,
        activation_cost=rng.uniform(o.activation_low, o.activation_high, size=m),
        task_pos=task_pos,
        demand=demand,
        reward=reward,
    )
