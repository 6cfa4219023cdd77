"""Episode records (``mrta-episode/1``), the JSON Lines event log, and replay.

An :class:`EpisodeRecord` holds the episode's scores (eq. 4 over the episode), its
per-round decision latencies and its event log: one JSON object per event with ``time``,
``type`` and, where they apply, ``robot`` and ``task``. :func:`replay` re-runs the log
against the instance — checking that every step is one the simulator's rules allow
(deployment after arrival, departures in list order with enough nominal resources, legs
and service taking their time) — and re-scores it from the instance alone: rewards,
activation costs and leg lengths come from the instance, never from the log's numbers.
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
from mrta_opt.evaluator import CAPACITY_TOL
from mrta_opt.fields import document, integer, number, require
from mrta_opt.fields import seed as check_seed
from mrta_opt.instance import Instance
from mrta_opt.io import dumps, finite_or_none, loads, read_json, read_text, write_atomic

FORMAT = "mrta-episode/1"
#: Slack on event times (floating sums of leg times).
TIME_TOL = 1e-6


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
        """(bound − return) / |bound| when a static upper bound is attached."""
        if self.bound is None or not math.isfinite(self.bound):
            return None
        return (self.bound - self.return_) / max(abs(self.bound), 1e-9)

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
    def from_dict(cls, data: Any, *, base: str | os.PathLike | None = None) -> "EpisodeRecord":
        data = document(data, FORMAT)
        if "events" in data:
            evs = data["events"]
        elif "events_path" in data:
            p = Path(data["events_path"])
            evs = read_jsonl(p if p.is_absolute() or base is None else Path(base) / p)
        else:
            evs = []
        if not isinstance(evs, list) or not all(isinstance(e, dict) for e in evs):
            raise InputError("events", "expected a list of event objects")
        num = lambda key: number(require(data, key, ""), key)  # noqa: E731
        count = lambda key: integer(require(data, key, ""), key, low=0)  # noqa: E731

        def text(key: str) -> str:
            v = require(data, key, "")
            if not isinstance(v, str):
                raise InputError(key, f"expected a string, got {v!r}"[:200])
            return v

        lat = data.get("round_latencies_s", [])
        if not isinstance(lat, list):
            raise InputError("round_latencies_s", "expected a list of seconds")
        return cls(instance=text("instance"), policy=text("policy"), seed=check_seed(require(data, "seed", "")),
                   noise_std=num("noise_std"), return_=num("return"), reward=num("reward"),
                   activation_cost=num("activation_cost"), distance_cost=num("distance_cost"),
                   distance=num("distance"), tasks_completed=count("tasks_completed"),
                   tasks_total=count("tasks_total"), robots_deployed=count("robots_deployed"),
                   robots_total=count("robots_total"), rounds=count("rounds"),
                   end_reason=text("end_reason"), end_time=num("end_time"),
                   latencies=tuple(number(x, f"round_latencies_s[{i}]", nonneg=True) for i, x in enumerate(lat)),
                   events=tuple(evs),
                   bound=None if data.get("bound") is None else number(data["bound"], "bound"))

    def dump(self, path: str | os.PathLike, *, jsonl: bool = False) -> None:
        """Write the record atomically; with ``jsonl`` the log goes to ``<stem>.events.jsonl`` beside it."""
        p = Path(path)
        if jsonl:
            ev_path = p.with_name(p.stem + ".events.jsonl")
            write_jsonl(ev_path, self.events)
            write_atomic(p, dumps(self.to_dict(events_path=ev_path.name)))
        else:
            write_atomic(p, dumps(self.to_dict()))

    @classmethod
    def load(cls, path: str | os.PathLike) -> "EpisodeRecord":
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


def replay(instance: Instance, events: Iterable[dict[str, Any]]) -> ReplayResult:
    """Check ``events`` against the simulator's rules on ``instance`` and re-score them.

    Raises :class:`InputError` naming the first event that breaks a rule.
    """
    inst = instance
    m, n = inst.m, inst.n
    arrived = [False] * m
    deployed = [False] * m
    gone = [False] * m
    node = [-1] * m
    queue: list[list[int]] = [[] for _ in range(m)]
    remaining = inst.capacity.astype(float).copy()
    leg_end = [math.nan] * m
    at_task = [-1] * m
    released = [False] * n
    done = [False] * n
    held = [-1] * n
    reward = act = dist = 0.0
    completed = robots = rounds = 0
    last_t = -math.inf

    def robot(ev: dict, where: str) -> int:
        rid = ev.get("robot")
        if rid not in inst._robot_index:
            raise InputError(where, f"unknown robot {rid!r}")
        return inst.robot_index(rid)

    def task(tid: Any, where: str) -> int:
        if tid not in inst._task_index:
            raise InputError(where, f"unknown task {tid!r}")
        return inst.task_index(tid)

    for k, ev in enumerate(events):
        where = f"events[{k}]"
        t = ev.get("time")
        typ = ev.get("type")
        if isinstance(t, bool) or not isinstance(t, (int, float)) or t < last_t - TIME_TOL:
            raise InputError(f"{where}.time", f"expected a non-decreasing time, got {t!r}")
        last_t = float(t)
        if typ == "robot_arrival":
            i = robot(ev, where)
            if abs(t - inst.arrival_time[i]) > TIME_TOL:
                raise InputError(where, f"robot arrives at {t}, instance says {inst.arrival_time[i]}")
            arrived[i] = True
        elif typ == "task_release":
            j = task(ev.get("task"), where)
            if abs(t - inst.release_time[j]) > TIME_TOL:
                raise InputError(where, f"task released at {t}, instance says {inst.release_time[j]}")
            released[j] = True
        elif typ == "round":
            rounds += 1
        elif typ == "assign":
            i = robot(ev, where)
            if not arrived[i] or gone[i] or queue[i]:
                raise InputError(where, "robot is not allocable")
            js = [task(x, f"{where}.tasks") for x in ev.get("tasks", [])]
            for j in js:
                if not released[j] or done[j] or held[j] >= 0:
                    raise InputError(where, f"task {inst.task_ids[j]!r} is not open")
                held[j] = i
            queue[i] = js
        elif typ == "deploy":
            i = robot(ev, where)
            if deployed[i] or not arrived[i]:
                raise InputError(where, "robot deployed twice or before it arrived")
            deployed[i] = True
            robots += 1
            act += float(inst.activation_cost[i])
        elif typ == "depart":
            i = robot(ev, where)
            j = task(ev.get("task"), where)
            if not deployed[i] or not queue[i] or queue[i][0] != j:
                raise InputError(where, "departure is not to the robot's next task")
            if np.any(inst.demand[j] > remaining[i] + CAPACITY_TOL):
                raise InputError(where, "robot departs for a task its remaining resources cannot cover")
            leg = float(inst.robot_task_dist[i, j] if node[i] < 0 else inst.task_task_dist[node[i], j])
            dist += leg
            node[i] = j
            leg_end[i] = float(t) + leg / inst.speed
        elif typ == "arrive":
            i = robot(ev, where)
            j = task(ev.get("task"), where)
            if node[i] != j or abs(t - leg_end[i]) > TIME_TOL * max(1.0, abs(t)):
                raise InputError(where, "arrival does not match the departure and the leg's travel time")
            at_task[i] = j
        elif typ == "complete":
            i = robot(ev, where)
            j = task(ev.get("task"), where)
            if at_task[i] != j or done[j] or held[j] != i:
                raise InputError(where, "completion of a task the robot is not at or does not hold")
            if t + TIME_TOL < leg_end[i] + inst.service_time[j]:
                raise InputError(where, "completed before its service time elapsed")
            used = np.asarray(ev.get("consumed", inst.demand[j]), float)
            if used.shape != (inst.k,) or np.any(used < 0) or np.any(used > remaining[i] + CAPACITY_TOL):
                raise InputError(f"{where}.consumed", "consumption is negative or exceeds what is left")
            remaining[i] = np.maximum(0.0, remaining[i] - used)
            done[j] = True
            queue[i].pop(0)
            at_task[i] = -1
            completed += 1
            reward += float(inst.reward[j])
        elif typ == "exhausted":
            i = robot(ev, where)
            for j in queue[i]:
                held[j] = -1
            queue[i] = []
            remaining[i] = 0.0
            gone[i] = True
        elif typ in ("retire", "drop"):
            gone[robot(ev, where)] = True
        elif typ == "return":
            i = robot(ev, where)
            dist += 0.0 if node[i] < 0 else float(inst.robot_task_dist[i, node[i]])
            node[i] = -1
        elif typ in ("finish", "end"):
            pass
        else:
            raise InputError(f"{where}.type", f"unknown event type {typ!r}")
    if inst.return_to_start and any(deployed[i] and node[i] >= 0 for i in range(m)):
        raise InputError("events", "return_to_start: a deployed robot never returned to its start")
    dc = inst.distance_cost * dist
    return ReplayResult(return_=reward - act - dc, reward=reward, activation_cost=act, distance=dist,
                        distance_cost=dc, tasks_completed=completed, robots_deployed=robots,
                        rounds=rounds)
