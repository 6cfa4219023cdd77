"""Episode records (``mrta-episode/1``), the JSON Lines event log, and replay.

An :class:`EpisodeRecord` holds the episode's scores (eq. 4 over the episode), its
per-round decision latencies and its event log: one JSON object per event with ``time``,
``type`` and, where they apply, ``robot`` and ``task``. :func:`replay` re-simulates the
log's allocations (each round's ``assign`` events) on the instance through the simulator
itself — so capacities, exhaustion, travel and service times, the horizon and the
active-robot limit are checked by the same rules that made the episode — and requires the
log to equal the re-simulated one, every event and every field; :func:`replay_record` also
checks every total of a record. Scores come from the re-simulation, never from the log.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from mrta_opt.errors import InputError
from mrta_opt.fields import document, is_number, json_integer, known_keys, number, require, unicode_text
from mrta_opt.instance import Instance
from mrta_opt.io import dumps, finite_or_none, loads, read_json, read_text, write_atomic
from mrta_opt.tolerances import RECHECK_TOL, gap

FORMAT = "mrta-episode/1"
#: The fields FORMATS.md defines; any other key (bar ``x-``/``x_`` extensions) is an error.
FIELDS = ("format", "instance", "policy", "seed", "noise_std", "return", "reward", "activation_cost",
          "distance_cost", "distance", "tasks_completed", "tasks_total", "robots_deployed", "robots_total",
          "rounds", "end_reason", "end_time", "latency_s", "round_latencies_s", "bound", "gap", "events",
          "events_path")
LATENCY_FIELDS = ("p50", "p95", "max", "mean")
#: How an episode ends (:mod:`mrta_opt.dynamic.simulator`); a record is of an ended episode.
END_REASONS = ("all_tasks_done", "no_robots", "no_progress", "horizon")
#: The ``type`` of every event the simulator logs (FORMATS.md, Episode record).
EVENT_TYPES = ("robot_arrival", "task_release", "round", "assign", "deploy", "depart", "arrive", "complete",
               "exhausted", "finish", "retire", "drop", "return", "end")


def latency_stats(latencies: Sequence[float]) -> dict[str, float | None]:
    """p50 / p95 / max / mean of per-round decision latencies (seconds); None when no rounds."""
    if not len(latencies):
        return {"p50": None, "p95": None, "max": None, "mean": None}
    a = np.asarray(latencies, float)
    return {"p50": float(np.percentile(a, 50)), "p95": float(np.percentile(a, 95)),
            "max": float(a.max()), "mean": float(a.mean())}


@dataclass(frozen=True)
class EpisodeRecord:
    instance: str
    policy: str
    seed: int
    noise_std: float
    return_: float
    reward: float
    activation_cost: float
    distance_cost: float
    distance: float
    tasks_completed: int
    tasks_total: int
    robots_deployed: int
    robots_total: int
    rounds: int
    end_reason: str
    end_time: float
    latencies: tuple[float, ...] = ()
    events: tuple[dict[str, Any], ...] = field(default=(), repr=False)
    bound: float | None = None

    @property
    def gap(self) -> float | None:
        """Gap of the return to a static upper bound (:func:`mrta_opt.tolerances.gap`), when attached."""
        if self.bound is None or not math.isfinite(self.bound):
            return None
        return gap(self.bound, self.return_)

    @property
    def latency(self) -> dict[str, float | None]:
        return latency_stats(self.latencies)

    def to_dict(self, *, events: bool = True, events_path: str | None = None) -> dict[str, Any]:
        d: dict[str, Any] = {
            "format": FORMAT, "instance": self.instance, "policy": self.policy, "seed": self.seed,
            "noise_std": self.noise_std, "return": self.return_, "reward": self.reward,
            "activation_cost": self.activation_cost, "distance_cost": self.distance_cost,
            "distance": self.distance, "tasks_completed": self.tasks_completed,
            "tasks_total": self.tasks_total, "robots_deployed": self.robots_deployed,
            "robots_total": self.robots_total, "rounds": self.rounds,
            "end_reason": self.end_reason, "end_time": self.end_time,
            "latency_s": self.latency, "round_latencies_s": list(self.latencies),
            "bound": finite_or_none(self.bound), "gap": self.gap,
        }
        if events_path is not None:
            d["events_path"] = events_path
        elif events:
            d["events"] = list(self.events)
        return d

    @classmethod
    def from_dict(cls, data: Any, *, base: str | os.PathLike | None = None) -> EpisodeRecord:
        data = document(data, FORMAT)
        known_keys(data, FIELDS, "")
        if "events_path" in data and not isinstance(data["events_path"], str):
            raise InputError("events_path", f"expected a file name, got {data['events_path']!r}"[:200])
        if "events" in data:
            evs = data["events"]
            where = "events"
        elif "events_path" in data:
            p = Path(unicode_text(data["events_path"], "events_path"))
            evs = read_jsonl(p if p.is_absolute() or base is None else Path(base) / p)
            where = str(p)
        else:
            evs = []
            where = "events"
        if not isinstance(evs, list):
            raise InputError("events", "expected a list of event objects")
        for k, ev in enumerate(evs):
            _check_event(ev, f"{where}[{k}]" if where == "events" else f"{where}:{k + 1}")
        num = lambda key: number(require(data, key, ""), key)  # noqa: E731
        count = lambda key: json_integer(require(data, key, ""), key, low=0)  # noqa: E731

        def text(key: str) -> str:
            v = require(data, key, "")
            if not isinstance(v, str):
                raise InputError(key, f"expected a string, got {v!r}"[:200])
            return unicode_text(v, key)

        lat = data.get("round_latencies_s", [])
        if not isinstance(lat, list):
            raise InputError("round_latencies_s", "expected a list of seconds")
        _check_latency_summary(data.get("latency_s"))
        if data.get("gap") is not None:
            number(data["gap"], "gap")  # derived from bound and return; checked, not kept
        end_reason = text("end_reason")
        if end_reason not in END_REASONS:
            raise InputError("end_reason", f"expected one of {', '.join(END_REASONS)}, got {end_reason!r}"[:200])
        return cls(instance=text("instance"), policy=text("policy"),
                   seed=json_integer(require(data, "seed", ""), "seed", low=0),
                   noise_std=num("noise_std"), return_=num("return"), reward=num("reward"),
                   activation_cost=num("activation_cost"), distance_cost=num("distance_cost"),
                   distance=num("distance"), tasks_completed=count("tasks_completed"),
                   tasks_total=count("tasks_total"), robots_deployed=count("robots_deployed"),
                   robots_total=count("robots_total"), rounds=count("rounds"),
                   end_reason=end_reason, end_time=num("end_time"),
                   latencies=tuple(number(x, f"round_latencies_s[{i}]", nonneg=True) for i, x in enumerate(lat)),
                   events=tuple(evs),
                   bound=None if data.get("bound") is None else number(data["bound"], "bound"))

    def dump(self, path: str | os.PathLike, *, jsonl: bool = False) -> None:
        """Write the record atomically; with ``jsonl`` the log goes to ``<stem>.events.jsonl`` beside it."""
        p = Path(path)
        if jsonl:
            ev_path = p.with_name(p.stem + ".events.jsonl")
            fresh = not ev_path.exists()
            write_jsonl(ev_path, self.events)
            try:
                write_atomic(p, dumps(self.to_dict(events_path=ev_path.name)))
            except BaseException:  # the record could not be written: no event log without it
                if fresh:
                    ev_path.unlink(missing_ok=True)
                raise
        else:
            write_atomic(p, dumps(self.to_dict()))

    @classmethod
    def load(cls, path: str | os.PathLike) -> EpisodeRecord:
        return cls.from_dict(read_json(path), base=Path(path).parent)

    def summary(self) -> str:
        lat = self.latency
        lat_s = "n/a" if lat["p50"] is None else f"p50 {lat['p50'] * 1e3:.1f} ms, p95 {lat['p95'] * 1e3:.1f} ms"
        b = "" if self.bound is None else f", bound {self.bound:.6g}"
        return (f"{self.policy} on {self.instance}: return {self.return_:.6g} (reward {self.reward:.6g}"
                f" - activation {self.activation_cost:.6g} - distance {self.distance_cost:.6g}){b}; "
                f"tasks {self.tasks_completed}/{self.tasks_total}, robots {self.robots_deployed}/"
                f"{self.robots_total}, {self.rounds} rounds, latency {lat_s}; ended by "
                f"{self.end_reason} at t={self.end_time:.6g}")


def _check_event(ev: Any, where: str) -> None:
    """An event object with a ``time`` >= 0 and a known ``type`` (its other fields depend on
    the type; replay compares them with the re-simulation)."""
    if not isinstance(ev, dict):
        raise InputError(where, "expected an event object")
    number(require(ev, "time", f"{where}."), f"{where}.time", nonneg=True)
    typ = require(ev, "type", f"{where}.")
    if typ not in EVENT_TYPES:
        raise InputError(f"{where}.type", f"unknown event type {typ!r}"[:120] + f" (known: {', '.join(EVENT_TYPES)})")


def _check_latency_summary(summary: Any) -> None:
    """``latency_s`` (derived from ``round_latencies_s``; checked, not kept): p50/p95/max/mean
    seconds >= 0 or null."""
    if summary is None:
        return
    if not isinstance(summary, dict):
        raise InputError("latency_s", "expected an object with p50, p95, max and mean")
    known_keys(summary, LATENCY_FIELDS, "latency_s.")
    for key in LATENCY_FIELDS:
        if summary.get(key) is not None:
            number(summary[key], f"latency_s.{key}", nonneg=True)


def write_jsonl(path: str | os.PathLike, events: Iterable[dict[str, Any]]) -> None:
    write_atomic(path, "".join(json.dumps(e, allow_nan=False) + "\n" for e in events))


def read_jsonl(path: str | os.PathLike) -> list[dict[str, Any]]:
    p = Path(path)
    out = []
    for no, line in enumerate(read_text(p).splitlines(), 1):
        if not line.strip():
            continue
        ev = loads(line, source=f"{p}:{no}")  # same rules as any JSON file: no NaN, no repeated keys
        if not isinstance(ev, dict):
            raise InputError(f"{p}:{no}", "expected a JSON object per line")
        out.append(ev)
    return out


#: Tolerance when comparing a logged number with the re-simulated one (relative and absolute):
#: far below any meaningful edit, far above the rounding of a JSON round trip.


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
                float(logged), float(resim), rel_tol=RECHECK_TOL, abs_tol=RECHECK_TOL):
            return where, says()
        return None
    return None if logged == resim else (where, says())


def _first_event_diff(logged: Sequence[Any], resim: Sequence[dict[str, Any]],
                      *, complete: bool) -> tuple[str, str] | None:
    """First difference between the logged events and the re-simulated ones; with
    ``complete`` the re-simulation has ended, so a length difference counts too."""
    for k, (a, b) in enumerate(zip(logged, resim)):
        d = _first_diff(a, b, f"events[{k}]")
        if d is not None:
            return d
    if complete and len(logged) > len(resim):
        return (f"events[{len(resim)}]", f"the re-simulated episode has ended before this event "
                f"(record has {len(logged)} events, re-simulation {len(resim)})")
    if len(logged) < len(resim):
        return (f"events[{len(logged)}]", f"missing from the record (re-simulation gives a "
                f"{resim[len(logged)].get('type')!r} event)")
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


def replay(instance: Instance, events: Sequence[dict[str, Any]], *, seed: int = 0,
           noise_std: float = 0.0) -> ReplayResult:
    """Re-simulate the log's allocations on ``instance`` and check the log against the result.

    Every round's allocation (its ``assign`` events) is handed to a fresh
    :class:`~mrta_opt.dynamic.simulator.Simulator` (same ``seed`` and ``noise_std`` as the
    episode, the logged decision latencies), so capacities, exhaustion, travel and service
    times, the horizon and the active-robot limit are the simulator's own rules; the log must
    then equal the re-simulated one event by event and field by field. Raises
    :class:`ReplayMismatch` naming the first differing event and field (or the assignment the
    simulator refuses). The scores returned come from the re-simulation alone.
    """
    from mrta_opt.dynamic.simulator import AllocationError, Simulator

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
            rid = next((r for r in where if exc.field == f"allocation.{r}"
                        or exc.field.startswith(f"allocation.{r}[")), None)
            at = f"events[{where[rid]}]" if rid is not None else f"events[{k_round}]"
            raise ReplayMismatch(at, f"the simulator refuses this assignment ({exc})") from None
    d = _first_event_diff(logged, sim.events, complete=sim.ended)
    if d is not None:
        raise ReplayMismatch(*d)
    if not sim.ended:  # every logged round applied, yet the episode goes on: log cut short
        raise ReplayMismatch(f"events[{len(logged)}]", "missing from the record: the re-simulated "
                             "episode holds another allocation round here")
    m = sim.metrics()
    return ReplayResult(return_=m["return"], reward=m["reward"], activation_cost=m["activation_cost"],
                        distance=m["distance"], distance_cost=m["distance_cost"],
                        tasks_completed=m["tasks_completed"], robots_deployed=m["robots_deployed"],
                        rounds=m["rounds"], end_reason=sim.end_reason or "", end_time=sim.time,
                        events=tuple(sim.events), latencies=tuple(sim.latencies))


def replay_record(instance: Instance, record: EpisodeRecord) -> ReplayResult:
    """:func:`replay` of ``record``'s log with its seed and noise, then every total of the
    record checked against the re-simulation (:class:`ReplayMismatch` names the first that differs)."""
    res = replay(instance, record.events, seed=record.seed, noise_std=record.noise_std)
    totals = (
        ("return", record.return_, res.return_), ("reward", record.reward, res.reward),
        ("activation_cost", record.activation_cost, res.activation_cost),
        ("distance_cost", record.distance_cost, res.distance_cost), ("distance", record.distance, res.distance),
        ("tasks_completed", record.tasks_completed, res.tasks_completed),
        ("tasks_total", record.tasks_total, instance.n),
        ("robots_deployed", record.robots_deployed, res.robots_deployed),
        ("robots_total", record.robots_total, instance.m), ("rounds", record.rounds, res.rounds),
        ("end_reason", record.end_reason, res.end_reason), ("end_time", record.end_time, res.end_time),
        ("round_latencies_s", list(record.latencies), list(res.latencies)),
    )
    for name, logged, resim in totals:
        d = _first_diff(logged, resim, name)
        if d is not None:
            raise ReplayMismatch(*d)
    return res
