"""Bad input found in review: each case must end with one stderr line naming the field,
exit 2, no traceback, and no output written (or replaced)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mrta_opt.cli import main
from mrta_opt.errors import InputError
from mrta_opt.io import loads
from mrta_opt.solution import Solution
from tests.cli_checks import expect_bad_input as bad

DATA = Path(__file__).parent / "data"
TINY = DATA / "tiny.json"


def test_negative_seed_is_bad_input(capsys, tmp_path):
    out = tmp_path / "s.json"
    bad(capsys, "solve", TINY, "--solver", "ga", "--time-limit", "0.2", "--seed", "-5", "-o", out, words=("seed",))
    assert not out.exists()
    bad(capsys, "simulate", TINY, "--seed", "-1", words=("seed",))


def test_json_objects_with_repeated_keys_are_refused():
    # a plan listing robot A0 twice would otherwise silently lose the first list
    with pytest.raises(InputError, match="A0"):
        loads('{"format": "mrta-solution/1", "routes": {"A0": ["T0"], "A0": ["T1"]}}')


@pytest.mark.parametrize(
    "extra, field",
    [
        ({"trace": [[True, 1.0]]}, "trace"),
        ({"trace": [[1e400, 1.0]]}, "trace"),
        ({"optimal": "no"}, "optimal"),
        ({"feasible": "no"}, "feasible"),
    ],
)
def test_solution_fields_are_type_checked(extra, field):
    with pytest.raises(InputError) as exc:
        Solution.from_dict({"format": "mrta-solution/1", "routes": {"A0": ["T0"]}, **extra})
    assert exc.value.field == field


def test_report_never_replaces_a_file_or_a_foreign_folder(capsys, tmp_path):
    db = tmp_path / "r.sqlite"
    assert (
        main(
            [
                "bench",
                "--instances",
                str(TINY),
                "--solvers",
                "greedy",
                "--time-limit",
                "0.2",
                "--executor",
                "inline",
                "--quiet",
                "--db",
                str(db),
            ]
        )
        == 0
    )
    victim = tmp_path / "notes.txt"
    victim.write_text("keep me")
    bad(capsys, "report", "--db", db, "--out", victim, "--no-bounds", words=(str(victim),))
    assert victim.read_text() == "keep me"
    folder = tmp_path / "work"
    folder.mkdir()
    (folder / "thesis.tex").write_text("keep me too")
    bad(capsys, "report", "--db", db, "--out", folder, "--no-bounds", words=(str(folder),))
    assert (folder / "thesis.tex").read_text() == "keep me too"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "r.sqlite", "work"]
    # an earlier report (or an empty folder) is still replaced
    report = tmp_path / "rep"
    assert main(["report", "--db", str(db), "--out", str(report), "--no-bounds"]) == 0
    assert main(["report", "--db", str(db), "--out", str(report), "--no-bounds"]) == 0
    assert (report / "report.md").is_file()


def test_unreadable_results_store(capsys, tmp_path):
    notdb = tmp_path / "x.sqlite"
    notdb.write_text(TINY.read_text())
    bad(capsys, "report", "--db", notdb, "--out", tmp_path / "rep", words=("--db",))
    bad(
        capsys,
        "bench",
        "--instances",
        TINY,
        "--solvers",
        "greedy",
        "--executor",
        "inline",
        "--quiet",
        "--db",
        notdb,
        words=("--db",),
    )
    bad(
        capsys,
        "bench",
        "--instances",
        TINY,
        "--solvers",
        "greedy",
        "--executor",
        "inline",
        "--quiet",
        "--db",
        tmp_path,
        words=("--db",),
    )
    assert notdb.read_text() == TINY.read_text()
    assert not (tmp_path / "rep").exists()


@pytest.mark.parametrize(
    "args, words",
    [
        (["--seed-list", "-1"], ("--seed-list",)),
        (["--seed-list", "0,0"], ("--seed-list", "0")),
        (["--seed-list", ","], ("--seed-list",)),
        (["--params", '{"greedy": {"nosuch": 1}}'], ("params.greedy.nosuch",)),
        (["--params", '{"ga": {"population": 50}}'], ("--params", "ga")),
    ],
)
def test_bad_bench_arguments_fail_before_running(capsys, tmp_path, args, words):
    db = tmp_path / "b.sqlite"
    bad(
        capsys,
        "bench",
        "--instances",
        TINY,
        "--solvers",
        "greedy",
        "--time-limit",
        "0.2",
        "--executor",
        "inline",
        "--quiet",
        "--db",
        db,
        *args,
        words=words,
    )
    assert not db.exists()


@pytest.mark.parametrize(
    "params, words",
    [
        ('{"tasks_per_robot": "x"}', ("tasks_per_robot",)),
        ('{"tasks_per_robot": 0}', ("tasks_per_robot",)),
        ('{"nosuch": 1}', ("nosuch",)),
    ],
)
def test_bad_nearest_policy_params(capsys, tmp_path, params, words):
    out = tmp_path / "rec.json"
    bad(capsys, "simulate", TINY, "--policy", "nearest", "--params", params, "-o", out, words=words)
    assert not out.exists()


def test_vrplib_set_with_a_repeated_instance_name(capsys, tmp_path, cvrplib_dir):
    vrp = sorted(Path(cvrplib_dir).glob("*.vrp"))[0]
    out = tmp_path / "set"
    bad(capsys, "import-vrplib", vrp, vrp, "--out-dir", out, words=(vrp.stem,))
    assert not out.exists()


@pytest.mark.parametrize(
    "solver, params, field",
    [
        ("ga", {"population": 2.5}, "params.population"),
        ("pso", {"swarm": 2.5}, "params.swarm"),
        ("ga", {"local_search": "yes"}, "params.local_search"),
        ("greedy", {"bundles": "x"}, "params.bundles"),
        ("pyvrp", {"scale": "x"}, "params.scale"),
        ("ortools", {"first_solution": 3}, "params.first_solution"),
    ],
)
def test_solver_parameter_types_are_checked(capsys, solver, params, field):
    bad(
        capsys, "solve", TINY, "--solver", solver, "--time-limit", "0.3", "--params", json.dumps(params), words=(field,)
    )


def test_whole_floats_still_count_as_integers():
    from mrta_opt.solvers.base import make_params
    from mrta_opt.solvers.ga import GaParams

    assert make_params(GaParams, {"population": 20.0}).population == 20


def test_event_log_lines_follow_the_json_rules(tmp_path):
    from mrta_opt.dynamic.record import read_jsonl

    log = tmp_path / "e.jsonl"
    log.write_text('{"t": 0, "type": "round"}\n{"t": NaN, "type": "round"}\n')
    with pytest.raises(InputError, match="e.jsonl:2"):
        read_jsonl(log)
    with pytest.raises(InputError, match="directory"):
        read_jsonl(tmp_path)


@pytest.mark.parametrize(
    "family, low, high",
    [
        ("uniform", "reward_low", "reward_high"),
        ("clustered", "activation_low", "activation_high"),
        ("paper-static", "reward_low", "reward_high"),
        ("paper-idealized", "general_reward_low", "general_reward_high"),
    ],
)
def test_generator_ranges_must_be_ordered(capsys, tmp_path, family, low, high):
    out = tmp_path / "set"
    bad(
        capsys,
        "generate",
        "--family",
        family,
        "--option",
        f"{low}=10",
        "--option",
        f"{high}=1",
        "--out",
        out,
        words=(f"options.{low}",),
    )
    assert not out.exists()


@pytest.mark.parametrize("target", ["os:getcwd", "collections:OrderedDict", "json:JSONDecodeError"])
def test_bench_refuses_a_module_class_that_is_not_a_solver(capsys, tmp_path, target):
    db = tmp_path / "b.sqlite"
    bad(
        capsys,
        "bench",
        "--instances",
        TINY,
        "--solvers",
        target,
        "--executor",
        "inline",
        "--quiet",
        "--db",
        db,
        words=("--solvers", target),
    )
    assert not db.exists()


@pytest.mark.parametrize(
    "key, value", [("return", "abc"), ("seed", True), ("rounds", 1.5), ("end_time", "3"), ("instance", 7)]
)
def test_episode_record_fields_are_named(key, value):
    from mrta_opt.dynamic.record import EpisodeRecord

    good = {
        "format": "mrta-episode/1",
        "instance": "x",
        "policy": "auction",
        "seed": 0,
        "noise_std": 0.0,
        "return": 1.0,
        "reward": 2.0,
        "activation_cost": 1.0,
        "distance_cost": 0.0,
        "distance": 0.0,
        "tasks_completed": 1,
        "tasks_total": 1,
        "robots_deployed": 1,
        "robots_total": 1,
        "rounds": 1,
        "end_reason": "all_tasks_done",
        "end_time": 3.0,
    }
    assert EpisodeRecord.from_dict(good).return_ == 1.0
    with pytest.raises(InputError) as exc:
        EpisodeRecord.from_dict({**good, key: value})
    assert exc.value.field == key
