"""Episode records (``mrta-episode/1``) and the JSON Lines event log.

An :class:`EpisodeRecord` holds the episode's scores (eq. 4 over the episode), its
per-round decision latencies and its event log: one JSON object per event with ``time``,
``type`` and, where they apply, ``robot`` and ``task``. Replaying a log through the
simulator is :mod:`mrta_opt.dynamic.replay` (kept apart: the simulator writes records, so
a record module that imported the simulator would close an import circle).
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
from mrta_opt.fields import document, json_integer, known_keys, number, require, unicode_text
from mrta_opt.io import dumps, finite_or_none, loads, read_json, read_text, write_atomic
from mrta_opt.tolerances import gap

FORMAT = "mrta-episode/1"
#: The fields FORMATS.md defines; any other key (bar ``x-``/``x_`` extensions) is an error.
FIELDS = (
    "format",
    "instance",
    "policy",
    "seed",
    "noise_std",
    "return",
    "reward",
    "activation_cost",
    "distance_cost",
    "distance",
    "tasks_completed",
    "tasks_total",
    "robots_deployed",
    "robots_total",
    "rounds",
    "end_reason",
    "end_time",
    "latency_s",
    "round_latencies_s",
    "bound",
    "gap",
    "events",
    "events_path",
)
LATENCY_FIELDS = ("p50", "p95", "max", "mean")
#: How an episode ends (:mod:`mrta_opt.dynamic.simulator`); a record is of an ended episode.
END_REASONS = ("all_tasks_done", "no_robots", "no_progress", "horizon")
#: The ``type`` of every event the simulator logs (FORMATS.md, Episode record).
EVENT_TYPES = (
    "robot_arrival",
    "task_release",
    "round",
    "assign",
    "deploy",
    "depart",
    "arrive",
    "complete",
    "exhausted",
    "finish",
    "retire",
    "drop",
    "return",
    "end",
)


def latency_stats(latencies: Sequence[float]) -> dict[str, float | None]:
    """p50 / p95 / max / mean of per-round decision latencies (seconds); None when no rounds."""
    if not len(latencies):
        return {"p50": None, "p95": None, "max": None, "mean": None}
    a = np.asarray(latencies, float)
    return {
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "max": float(a.max()),
        "mean": float(a.mean()),
    }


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
            "format": FORMAT,
            "instance": self.instance,
            "policy": self.policy,
            "seed": self.seed,
            "noise_std": self.noise_std,
            "return": self.return_,
            "reward": self.reward,
            "activation_cost": self.activation_cost,
            "distance_cost": self.distance_cost,
            "distance": self.distance,
            "tasks_completed": self.tasks_completed,
            "tasks_total": self.tasks_total,
            "robots_deployed": self.robots_deployed,
            "robots_total": self.robots_total,
            "rounds": self.rounds,
            "end_reason": self.end_reason,
            "end_time": self.end_time,
            "latency_s": self.latency,
            "round_latencies_s": list(self.latencies),
            "bound": finite_or_none(self.bound),
            "gap": self.gap,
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
        return cls(
            instance=text("instance"),
            policy=text("policy"),
            seed=json_integer(require(data, "seed", ""), "seed", low=0),
            noise_std=num("noise_std"),
            return_=num("return"),
            reward=num("reward"),
            activation_cost=num("activation_cost"),
            distance_cost=num("distance_cost"),
            distance=num("distance"),
            tasks_completed=count("tasks_completed"),
            tasks_total=count("tasks_total"),
            robots_deployed=count("robots_deployed"),
            robots_total=count("robots_total"),
            rounds=count("rounds"),
            end_reason=end_reason,
            end_time=num("end_time"),
            latencies=tuple(number(x, f"round_latencies_s[{i}]", nonneg=True) for i, x in enumerate(lat)),
            events=tuple(evs),
            bound=None if data.get("bound") is None else number(data["bound"], "bound"),
        )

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
        return (
            f"{self.policy} on {self.instance}: return {self.return_:.6g} (reward {self.reward:.6g}"
            f" - activation {self.activation_cost:.6g} - distance {self.distance_cost:.6g}){b}; "
            f"tasks {self.tasks_completed}/{self.tasks_total}, robots {self.robots_deployed}/"
            f"{self.robots_total}, {self.rounds} rounds, latency {lat_s}; ended by "
            f"{self.end_reason} at t={self.end_time:.6g}"
        )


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
