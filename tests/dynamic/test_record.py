"""Episode records: replay and re-score, JSON / JSON Lines round trips, tampering, the CLI."""

from __future__ import annotations

import json

import pytest

from mrta_opt.cli import main
from mrta_opt.dynamic.policies import AuctionPolicy, NearestPolicy
from mrta_opt.dynamic.record import EpisodeRecord, latency_stats, read_jsonl, replay
from mrta_opt.dynamic.scenario import staggered_arrivals
from mrta_opt.dynamic.simulator import simulate
from mrta_opt.errors import InputError


@pytest.fixture
def episode(make_instance):
    inst = staggered_arrivals(make_instance(24, 7, seed=9, return_to_start=True), interval=5.0,
                              max_active_robots=3)
    inst = inst.replace(service_time=inst.service_time + 0.5)
    return inst, simulate(inst, AuctionPolicy(), seed=3)


@pytest.mark.parametrize("return_to_start", [False, True])
@pytest.mark.parametrize("noise", [0.0, 0.4])
def test_replay_rescores_to_the_same_return(make_instance, return_to_start, noise):
    inst = staggered_arrivals(make_instance(20, 6, seed=2, return_to_start=return_to_start), interval=4.0)
    for policy in (AuctionPolicy(), NearestPolicy(tasks_per_robot=4)):
        rec = simulate(inst, policy, seed=1, noise_std=noise)
        res = replay(inst, rec.events)
        assert res.return_ == pytest.approx(rec.return_, abs=1e-9)
        assert (res.tasks_completed, res.robots_deployed, res.rounds) == (
            rec.tasks_completed, rec.robots_deployed, rec.rounds)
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
    with pytest.raises(InputError, match="departure"):
        replay(inst, evs[: departs[0]] + evs[departs[0] + 1:])  # a robot teleports
    k = next(k for k, e in enumerate(evs) if e["type"] == "arrive")
    early = evs[:k] + [dict(evs[k], time=evs[k]["time"] - 1.0)] + evs[k + 1:]
    with pytest.raises(InputError, match="time"):
        replay(inst, early)  # faster than the speed allows
    k = next(k for k, e in enumerate(evs) if e["type"] == "complete")
    twice = evs[: k + 1] + [evs[k]] + evs[k + 1:]
    with pytest.raises(InputError):
        replay(inst, twice)
    with pytest.raises(InputError, match="unknown event type"):
        replay(inst, evs + [{"time": evs[-1]["time"], "type": "teleport"}])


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
    assert "match" in capsys.readouterr().out
    assert main(["simulate", str(scen), "--policy", "nearest", "--events-jsonl", "-o", str(out)]) == 0
    assert (tmp_path / "out" / "record.events.jsonl").exists()


@pytest.mark.parametrize("argv, msg", [
    (["--policy", "nope"], "unknown policy"),
    (["--policy", "rolling:nope"], "unknown solver"),
    (["--policy", "rolling:greedy", "--time-limit", "-1"], "time_limit"),
    (["--noise-std", "-0.5"], "noise_std"),
    (["--params", "[1]"], "--params"),
])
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
