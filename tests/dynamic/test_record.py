"""Episode records: replay and re-score, JSON / JSON Lines round trips, tampering, the CLI."""

from __future__ import annotations

import json

import pytest

from mrta_opt.cli import main
from mrta_opt.dynamic.policies import AuctionPolicy, NearestPolicy, StaticPlanPolicy
from mrta_opt.dynamic.record import EpisodeRecord, latency_stats, read_jsonl
from mrta_opt.dynamic.replay import ReplayMismatch, replay, replay_record
from mrta_opt.dynamic.scenario import staggered_arrivals
from mrta_opt.dynamic.simulator import simulate

from .conftest import scenario


@pytest.fixture
def episode(make_instance):
    inst = staggered_arrivals(make_instance(24, 7, seed=9, return_to_start=True), interval=5.0, max_active_robots=3)
    inst = inst.replace(service_time=inst.service_time + 0.5)
    return inst, simulate(inst, AuctionPolicy(), seed=3)


@pytest.mark.parametrize("return_to_start", [False, True])
@pytest.mark.parametrize("noise", [0.0, 0.4])
def test_replay_rescores_to_the_same_return(make_instance, return_to_start, noise):
    inst = staggered_arrivals(make_instance(20, 6, seed=2, return_to_start=return_to_start), interval=4.0)
    for policy in (AuctionPolicy(), NearestPolicy(tasks_per_robot=4)):
        rec = simulate(inst, policy, seed=1, noise_std=noise)
        res = replay_record(inst, rec)
        assert res.return_ == pytest.approx(rec.return_, abs=1e-9) and res.events == rec.events
        assert (res.tasks_completed, res.robots_deployed, res.rounds) == (
            rec.tasks_completed,
            rec.robots_deployed,
            rec.rounds,
        )
        assert rec.return_ == pytest.approx(rec.reward - rec.activation_cost - rec.distance_cost)


def test_record_round_trips_inline_and_jsonl(tmp_path, episode):
    inst, rec = episode
    assert rec.rounds == len(rec.latencies) > 0
    for jsonl in (False, True):
        path = tmp_path / f"rec-{jsonl}.json"
        rec.dump(path, jsonl=jsonl)
        data = json.loads(path.read_text())
        assert data["return"] == rec.return_ and data["format"] == "mrta-episode/1"
        assert ("events_path" in data) == jsonl and ("events" in data) != jsonl
        back = EpisodeRecord.load(path)
        assert back.events == rec.events and back.return_ == rec.return_
        assert replay(inst, back.events).return_ == pytest.approx(rec.return_)
    assert read_jsonl(tmp_path / "rec-True.events.jsonl") == list(rec.events)


def test_replay_rejects_a_tampered_log(episode):
    inst, rec = episode
    evs = [dict(e) for e in rec.events]
    departs = [k for k, e in enumerate(evs) if e["type"] == "depart"]
    with pytest.raises(ReplayMismatch, match=rf"events\[{departs[0]}\]"):
        replay(inst, evs[: departs[0]] + evs[departs[0] + 1 :])  # a robot teleports
    k = next(k for k, e in enumerate(evs) if e["type"] == "arrive")
    early = evs[:k] + [dict(evs[k], time=evs[k]["time"] - 1.0)] + evs[k + 1 :]
    with pytest.raises(ReplayMismatch, match=rf"events\[{k}\]\.time"):
        replay(inst, early)  # faster than the speed allows
    k = next(k for k, e in enumerate(evs) if e["type"] == "complete")
    twice = evs[: k + 1] + [evs[k]] + evs[k + 1 :]
    with pytest.raises(ReplayMismatch, match=rf"events\[{k + 1}\]"):
        replay(inst, twice)
    with pytest.raises(ReplayMismatch, match=rf"events\[{len(evs)}\].*ended"):
        replay(inst, evs + [{"time": evs[-1]["time"], "type": "teleport"}])
    with pytest.raises(ReplayMismatch, match=rf"events\[{len(evs) - 1}\].*missing"):
        replay(inst, evs[:-1])  # cut short


def _forged(tmp_path, inst, events):
    """Scenario and record files for a hand-written log, its totals summed from the log itself."""
    scen, path = tmp_path / "scenario.json", tmp_path / "forged.json"
    inst.dump(scen)
    reward = sum(e.get("reward", 0.0) for e in events if e["type"] == "complete")
    dist = sum(e.get("distance", 0.0) for e in events if e["type"] == "depart")
    rec = EpisodeRecord(
        instance=inst.name,
        policy="forged",
        seed=0,
        noise_std=0.0,
        return_=reward - dist,
        reward=reward,
        activation_cost=0.0,
        distance_cost=dist,
        distance=dist,
        tasks_completed=sum(e["type"] == "complete" for e in events),
        tasks_total=inst.n,
        robots_deployed=1,
        robots_total=inst.m,
        rounds=1,
        end_reason=events[-1].get("reason", "no_progress"),
        end_time=events[-1]["time"],
        events=tuple(events),
    )
    rec.dump(path)
    return scen, path


def _head(robots):
    evs = [{"time": 0.0, "type": "robot_arrival", "robot": r} for r in robots]
    return evs + [
        {"time": 0.0, "type": "task_release", "task": "T0"},
        {"time": 0.0, "type": "task_release", "task": "T1"},
        {"time": 0.0, "type": "round", "round": 0, "robots": ["A0"], "tasks": 2},
    ]


def _trip(t0, task, leg, consumed):
    return [
        {"time": t0, "type": "depart", "robot": "A0", "task": task, "distance": leg},
        {"time": t0 + leg, "type": "arrive", "robot": "A0", "task": task},
        {"time": t0 + leg, "type": "complete", "robot": "A0", "task": task, "reward": 5.0, "consumed": consumed},
    ]


def test_replay_re_simulates_capacity_horizon_and_fleet_limit(tmp_path, capsys):
    # issue 15 item 12: a log that consumes nothing, runs past the horizon or deploys more
    # robots than the fleet limit was "match"ed, exit 0, because only its return was compared
    start = [
        {"time": 0.0, "type": "assign", "robot": "A0", "tasks": ["T0", "T1"]},
        {"time": 0.0, "type": "deploy", "robot": "A0", "cost": 0.0},
    ]
    robot = [(0, 0, [1], 0.0, 0.0)]
    tasks = [(1, 0, [1], 5.0, 0.0), (2, 0, [1], 5.0, 0.0)]
    over_capacity = (
        scenario(robot, tasks),
        _head(["A0"])
        + start
        + _trip(0.0, "T0", 1.0, [0.0])
        + _trip(1.0, "T1", 1.0, [0.0])
        + [
            {"time": 2.0, "type": "retire", "robot": "A0"},
            {"time": 2.0, "type": "end", "reason": "all_tasks_done", "return": 8.0},
        ],
        "events[8].consumed[0]",
    )
    past_horizon = (
        scenario([(0, 0, [2], 0.0, 0.0)], tasks, horizon=1.5),
        _head(["A0"])
        + start
        + _trip(0.0, "T0", 1.0, [1.0])
        + _trip(1.0, "T1", 1.0, [1.0])
        + [
            {"time": 2.0, "type": "retire", "robot": "A0"},
            {"time": 2.0, "type": "end", "reason": "all_tasks_done", "return": 8.0},
        ],
        "events[10].time",
    )
    fleet = (
        scenario([(0, 0, [2], 0.0, 0.0), (0, 0, [2], 0.0, 0.0)], tasks, max_active_robots=1),
        _head(["A0", "A1"])
        + [start[0] | {"tasks": ["T0"]}, start[1], {"time": 0.0, "type": "assign", "robot": "A1", "tasks": ["T1"]}],
        "events[7]: the simulator refuses",
    )
    for inst, evs, where in (over_capacity, past_horizon, fleet):
        scen, path = _forged(tmp_path, inst, evs)
        assert main(["simulate", str(scen), "--replay", str(path)]) == 1
        out = capsys.readouterr().out
        assert out.count("\n") == 1 and "MISMATCH at " + where in out, out
    # the honest logs of the same plans replay
    for inst, _, _ in (over_capacity, past_horizon, fleet):
        rec = simulate(inst, StaticPlanPolicy({"A0": ["T0", "T1"]}))
        assert replay_record(inst, rec).return_ == rec.return_


@pytest.mark.parametrize(
    "edit, where",
    [
        (lambda d, e: e("complete").update(reward=999.0), "reward"),
        (lambda d, e: e("depart").update(distance=0.0), "distance"),
        (lambda d, e: e("deploy").update(cost=0.0), "cost"),
        (lambda d, e: e("complete").update(consumed=[0.0, 0.0, 0.0]), "consumed[0]"),
        (lambda d, e: e("arrive").update(time=e("arrive")["time"] + 0.25), "time"),
        (lambda d, e: d.update(tasks_completed=d["tasks_completed"] + 1), "tasks_completed"),
        (lambda d, e: d.update(distance=d["distance"] + 1.0), "distance"),
        (lambda d, e: d.update(end_reason="horizon"), "end_reason"),
    ],
)
def test_cli_replay_names_the_first_edited_event_field_or_total(tmp_path, episode, capsys, edit, where):
    inst, rec = episode
    scen, path = tmp_path / "scenario.json", tmp_path / "record.json"
    inst.dump(scen)
    data = rec.to_dict()
    found = {}

    def first(typ):
        if typ not in found:
            found[typ] = next(k for k, ev in enumerate(data["events"]) if ev["type"] == typ)
        return data["events"][found[typ]]

    edit(data, first)
    path.write_text(json.dumps(data))
    assert main(["simulate", str(scen), "--replay", str(path)]) == 1
    out = capsys.readouterr().out
    want = f"events[{next(iter(found.values()))}].{where}" if found else where
    assert f"MISMATCH at {want}: record says" in out and out.count("\n") == 1, out


def test_latency_stats():
    s = latency_stats([0.1, 0.2, 0.3, 0.4])
    assert s["p50"] == pytest.approx(0.25) and s["max"] == 0.4
    assert latency_stats([])["p50"] is None


def test_cli_simulate_writes_a_record_and_replays(tmp_path, episode, capsys):
    inst, _ = episode
    scen = tmp_path / "scenario.json"
    inst.dump(scen)
    out = tmp_path / "out" / "record.json"
    assert main(["simulate", str(scen), "--policy", "auction", "-o", str(out), "--seed", "3"]) == 0
    data = json.loads(out.read_text())
    assert data["return"] == pytest.approx(simulate(inst, AuctionPolicy(), seed=3).return_)
    assert "return" in capsys.readouterr().out
    assert main(["simulate", str(scen), "--replay", str(out)]) == 0
    assert "every event and total matches" in capsys.readouterr().out
    assert main(["simulate", str(scen), "--policy", "nearest", "--events-jsonl", "-o", str(out)]) == 0
    assert (tmp_path / "out" / "record.events.jsonl").exists()


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--policy", "nope"], "unknown policy"),
        (["--policy", "rolling:nope"], "unknown solver"),
        (["--policy", "rolling:greedy", "--time-limit", "-1"], "--time-limit"),
        (["--noise-std", "-0.5"], "noise_std"),
        (["--params", "[1]"], "--params"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(tmp_path, episode, capsys, argv, msg):
    inst, _ = episode
    scen = tmp_path / "scenario.json"
    inst.dump(scen)
    assert main(["simulate", str(scen), *argv]) == 2
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1


def test_cli_missing_scenario(tmp_path, capsys):
    assert main(["simulate", str(tmp_path / "none.json")]) == 2
    assert "no such file" in capsys.readouterr().err
