"""Replay of an episode's event log: re-simulate its allocations and check the log.

:func:`replay` re-simulates the log's allocations (each round's ``assign`` events) on the
instance through the simulator itself — so capacities, exhaustion, travel and service times,
the horizon and the active-robot limit are checked by the same rules that made the episode —
and requires the log to equal the re-simulated one, every event and every field;
:func:`replay_record` also checks every total of an :class:`~mrta_opt.dynamic.record.EpisodeRecord`.
Scores come from the re-simulation, never from the log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

from mrta_opt.dynamic.record import EpisodeRecord
from mrta_opt.dynamic.simulator import AllocationError, Simulator
from mrta_opt.errors import InputError
from mrta_opt.fields import is_number
from mrta_opt.instance import Instance
from mrta_opt.tolerances import RECHECK_TOL


class ReplayMismatch(InputError):
    """A record does not reproduce: an event or total differs from re-simulating its allocations.

    ``field`` names the first difference (``events[17].reward``, ``tasks_completed``)."""


@dataclass
class ReplayResult:
    return_: float
    reward: float
    activation_cost: float
    distance: float
    distance_cost: float
    tasks_completed: int
    robots_deployed: int
    rounds: int
    end_reason: str = ""
    end_time: float = 0.0
    events: tuple[dict[str, Any], ...] = field(default=(), repr=False)
    latencies: tuple[float, ...] = ()


def _short(x: Any) -> str:
    return repr(x)[:60]


def _first_diff(logged: Any, resim: Any, where: str) -> tuple[str, str] | None:
    """The first place where the logged value differs from the re-simulated one, as
    ``(field path, problem)``; None when they agree (numbers within :data:`~mrta_opt.tolerances.RECHECK_TOL`)."""

    def says() -> str:
        return f"record says {_short(logged)}, re-simulation gives {_short(resim)}"

    if isinstance(resim, dict):
        if not isinstance(logged, dict):
            return where, says()
        for key, value in resim.items():
            if key not in logged:
                return f"{where}.{key}", f"missing from the record (re-simulation gives {_short(value)})"
            d = _first_diff(logged[key], value, f"{where}.{key}")
            if d is not None:
                return d
        for key in logged:
            if key not in resim:
                return f"{where}.{key}", f"not in the re-simulated event (record says {_short(logged[key])})"
        return None
    if isinstance(resim, (list, tuple)):
        if not isinstance(logged, (list, tuple)):
            return where, says()
        for i, (a, b) in enumerate(zip(logged, resim)):
            d = _first_diff(a, b, f"{where}[{i}]")
            if d is not None:
                return d
        if len(logged) != len(resim):
            return where, f"record has {len(logged)} values, re-simulation {len(resim)}"
        return None
    if isinstance(resim, bool) or isinstance(logged, bool):
        return None if type(logged) is type(resim) and logged == resim else (where, says())
    if isinstance(resim, (int, float)):
        if not isinstance(logged, (int, float)) or not math.isclose(
            float(logged), float(resim), rel_tol=RECHECK_TOL, abs_tol=RECHECK_TOL
        ):
            return where, says()
        return None
    return None if logged == resim else (where, says())


def _first_event_diff(
    logged: Sequence[Any], resim: Sequence[dict[str, Any]], *, complete: bool
) -> tuple[str, str] | None:
    """First difference between the logged events and the re-simulated ones; with
    ``complete`` the re-simulation has ended, so a length difference counts too."""
    for k, (a, b) in enumerate(zip(logged, resim)):
        d = _first_diff(a, b, f"events[{k}]")
        if d is not None:
            return d
    if complete and len(logged) > len(resim):
        return (
            f"events[{len(resim)}]",
            f"the re-simulated episode has ended before this event "
            f"(record has {len(logged)} events, re-simulation {len(resim)})",
        )
    if len(logged) < len(resim):
        return (
            f"events[{len(logged)}]",
            f"missing from the record (re-simulation gives a {resim[len(logged)].get('type')!r} event)",
        )
    return None


def _rounds(events: Sequence[Any]) -> list[tuple[int, dict[str, Any], dict[str, int], float | None]]:
    """Each logged allocation round: (index of its ``round`` event, the allocation its
    ``assign`` events give, robot id -> index of its ``assign`` event, its logged latency)."""
    rounds: list[tuple[int, dict[str, Any], dict[str, int], float | None]] = []
    for k, ev in enumerate(events):
        typ = ev.get("type") if isinstance(ev, dict) else None
        if typ == "round":
            lat = ev.get("latency_s")
            rounds.append((k, {}, {}, float(lat) if is_number(lat) and lat >= 0 else None))
        elif typ == "assign" and rounds:
            rid = ev.get("robot")
            _, alloc, where, _ = rounds[-1]
            # a second assign of one robot in a round, or one that is no string, is never
            # applied: the comparison of the logs names it
            if isinstance(rid, str) and rid not in alloc:
                alloc[rid] = ev.get("tasks")
                where[rid] = k
    return rounds


def replay(
    instance: Instance, events: Sequence[dict[str, Any]], *, seed: int = 0, noise_std: float = 0.0
) -> ReplayResult:
    """Re-simulate the log's allocations on ``instance`` and check the log against the result.

    Every round's allocation (its ``assign`` events) is handed to a fresh
    :class:`~mrta_opt.dynamic.simulator.Simulator` (same ``seed`` and ``noise_std`` as the
    episode, the logged decision latencies), so capacities, exhaustion, travel and service
    times, the horizon and the active-robot limit are the simulator's own rules; the log must
    then equal the re-simulated one event by event and field by field. Raises
    :class:`ReplayMismatch` naming the first differing event and field (or the assignment the
    simulator refuses). The scores returned come from the re-simulation alone.
    """
    logged = list(events)
    sim = Simulator(instance, seed=seed, noise_std=noise_std)
    snap = sim.reset()
    for k_round, alloc, where, latency in _rounds(logged):
        if snap is None:
            break  # the log holds more rounds than the episode: the comparison below names it
        try:
            snap = sim.step(alloc, latency_s=latency)
        except AllocationError as exc:
            d = _first_event_diff(logged, sim.events, complete=False)
            if d is not None:  # the log went astray before this round
                raise ReplayMismatch(*d) from None
            rid = next(
                (r for r in where if exc.field == f"allocation.{r}" or exc.field.startswith(f"allocation.{r}[")), None
            )
            at = f"events[{where[rid]}]" if rid is not None else f"events[{k_round}]"
            raise ReplayMismatch(at, f"the simulator refuses this assignment ({exc})") from None
    d = _first_event_diff(logged, sim.events, complete=sim.ended)
    if d is not None:
        raise ReplayMismatch(*d)
    if not sim.ended:  # every logged round applied, yet the episode goes on: log cut short
        raise ReplayMismatch(
            f"events[{len(logged)}]",
            "missing from the record: the re-simulated episode holds another allocation round here",
        )
    m = sim.metrics()
    return ReplayResult(
        return_=m["return"],
        reward=m["reward"],
        activation_cost=m["activation_cost"],
        distance=m["distance"],
        distance_cost=m["distance_cost"],
        tasks_completed=m["tasks_completed"],
        robots_deployed=m["robots_deployed"],
        rounds=m["rounds"],
        end_reason=sim.end_reason or "",
        end_time=sim.time,
        events=tuple(sim.events),
        latencies=tuple(sim.latencies),
    )


def replay_record(instance: Instance, record: EpisodeRecord) -> ReplayResult:
    """:func:`replay` of ``record``'s log with its seed and noise, then every total of the
    record checked against the re-simulation (:class:`ReplayMismatch` names the first that differs)."""
    res = replay(instance, record.events, seed=record.seed, noise_std=record.noise_std)
    totals = (
        ("return", record.return_, res.return_),
        ("reward", record.reward, res.reward),
        ("activation_cost", record.activation_cost, res.activation_cost),
        ("distance_cost", record.distance_cost, res.distance_cost),
        ("distance", record.distance, res.distance),
        ("tasks_completed", record.tasks_completed, res.tasks_completed),
        ("tasks_total", record.tasks_total, instance.n),
        ("robots_deployed", record.robots_deployed, res.robots_deployed),
        ("robots_total", record.robots_total, instance.m),
        ("rounds", record.rounds, res.rounds),
        ("end_reason", record.end_reason, res.end_reason),
        ("end_time", record.end_time, res.end_time),
        ("round_latencies_s", list(record.latencies), list(res.latencies)),
    )
    for name, logged, resim in totals:
        d = _first_diff(logged, resim, name)
        if d is not None:
            raise ReplayMismatch(*d)
    return res
