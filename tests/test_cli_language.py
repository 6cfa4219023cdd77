"""One CLI language: ``--seeds`` means the same in every command, ``-o/--out`` wherever output
is written, ``--version``, descriptions with examples and real defaults in every ``--help``,
``mrta solvers --params NAME``, and the hints (another instance's solution, a ``.vrp`` file
where JSON is expected, what ``import-vrplib`` wrote)."""

from __future__ import annotations

import argparse
import json
import sqlite3
from pathlib import Path

import pytest

from mrta_opt import __version__
from mrta_opt.cli import build_parser, main
from mrta_opt.solvers.params_doc import field_docs
from tests.cli_checks import expect_bad_input as bad

DATA = Path(__file__).parent / "data"
TINY = DATA / "tiny.json"


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"mrta-opt {__version__}"


@pytest.mark.parametrize("name", sorted(_subparsers()))
def test_every_subcommand_has_a_description_examples_and_defaults(name):
    p = _subparsers()[name]
    assert p.description and len(p.description) > 20
    assert p.epilog and "examples:" in p.epilog and f"mrta {name}" in p.epilog
    text = p.format_help()
    assert "(default: None)" not in text and "(default: False)" not in text
    formatter = p._get_formatter()
    for action in p._actions:  # every option with a real default shows it, once
        if action.option_strings and action.help and action.default not in (None, False, argparse.SUPPRESS, []):
            assert "%(default)" in formatter._get_help_string(action), (name, action.dest)
            assert "(default " not in action.help, (name, action.dest)  # no hand-written second copy


def test_seeds_mean_the_same_in_generate_bench_and_demo(tmp_path, capsys):
    out = tmp_path / "set"
    assert main(["generate", "--family", "uniform", "--n", "5", "--m", "2", "--seeds", "3", "-o", str(out)]) == 0
    assert [e["seed"] for e in json.loads((out / "manifest.json").read_text())["instances"]] == [3]
    out2 = tmp_path / "set2"
    assert main(["generate", "--family", "uniform", "--n", "5", "--m", "2", "--n-seeds", "2", "--out", str(out2)]) == 0
    assert [e["seed"] for e in json.loads((out2 / "manifest.json").read_text())["instances"]] == [0, 1]
    db = tmp_path / "r.sqlite"
    common = [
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
    assert main([*common, "--seeds", "3"]) == 0
    assert "--n-seeds 3" in capsys.readouterr().err  # the note for the old meaning
    assert main([*common, "--n-seeds", "2"]) == 0
    assert main([*common, "--seeds", "5-6,9"]) == 0
    assert main([*common, "--seed-list", "7"]) == 0  # the old spelling still works
    with sqlite3.connect(db) as conn:
        assert sorted(r[0] for r in conn.execute("SELECT seed FROM runs")) == [0, 1, 3, 5, 6, 7, 9]
    bad(capsys, *common, "--seeds", "1", "--n-seeds", "2", words=("--n-seeds", "--seeds"))
    bad(capsys, *common, "--n-seeds", "0", words=("--n-seeds",))
    bad(capsys, *common, "--seeds", "4-2", words=("--seeds",))


def test_out_is_accepted_wherever_output_is_written(tmp_path, capsys):
    for flag in ("-o", "--out", "--output"):
        target = tmp_path / f"sol{flag}.json"
        assert main(["solve", str(TINY), "--solver", "greedy", "--time-limit", "0.2", flag, str(target)]) == 0
        assert json.loads(target.read_text())["format"] == "mrta-solution/1"
    record = tmp_path / "rec.json"
    assert main(["simulate", str(TINY), "--policy", "nearest", "--out", str(record)]) == 0
    assert json.loads(record.read_text())["format"] == "mrta-episode/1"
    report = tmp_path / "rep"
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
                str(tmp_path / "r.sqlite"),
                "-o",
                str(report),
            ]
        )
        == 0
    )
    assert (report / "report.md").is_file()


def test_solvers_params_prints_fields_types_defaults_and_meanings(capsys):
    assert main(["solvers", "--params", "ga"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split(None, 3) for line in out.splitlines()[3:]}
    assert rows["population"][1:3] == ["int", "50"]
    assert rows["local_search"][1:3] == ["bool", "False"]
    assert rows["local_search"][3].startswith("Polish the final plan")
    bad(capsys, "solvers", "--params", "nope", words=("--params", "nope"))


def test_params_doc_reads_comment_conventions():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class P:
        #: First line
        #: and its second line.
        a: int = 1
        b: float = 0.5  # trailing comment
        #: Shared by c and d.
        c: str = "x"
        d: str = "y"

        e: bool = False

    docs = {d.name: d for d in field_docs(P)}
    assert (docs["a"].type, docs["a"].default, docs["a"].meaning) == ("int", "1", "First line and its second line.")
    assert docs["b"].meaning == "trailing comment"
    assert docs["c"].meaning == "Shared by c and d." and docs["d"].meaning == "(with c) Shared by c and d."
    assert docs["e"].meaning == "" and docs["e"].default == "False"

    @dataclass(frozen=True)
    class Q(P):
        #: Own field.
        f: int = 0

    docs = {d.name: d for d in field_docs(Q)}  # inherited fields keep their base class's meaning
    assert docs["a"].meaning == "First line and its second line." and docs["f"].meaning == "Own field."


def test_evaluate_warns_when_the_solution_names_another_instance(tmp_path, capsys):
    assert main(["evaluate", str(TINY), str(DATA / "tiny_solution.json")]) == 0
    assert "warning" not in capsys.readouterr().err
    other = tmp_path / "sol.json"
    other.write_text(json.dumps({**json.loads((DATA / "tiny_solution.json").read_text()), "instance": "other"}))
    assert main(["evaluate", str(TINY), str(other)]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "'other'" in err and "'tiny-hand'" in err


def test_vrplib_file_hints_at_import_and_import_says_what_it_wrote(tmp_path, capsys, cvrplib_dir):
    vrp = sorted(Path(cvrplib_dir).glob("*.vrp"))[0]
    bad(capsys, "solve", vrp, "--solver", "greedy", words=("VRPLIB", "mrta import-vrplib"))
    bad(capsys, "evaluate", vrp, DATA / "tiny_solution.json", words=("mrta import-vrplib",))
    target = tmp_path / "p.json"
    assert main(["import-vrplib", str(vrp), "-o", str(target)]) == 0
    err = capsys.readouterr().err
    assert f"-> {target}" in err and "tasks" in err and json.loads(target.read_text())["format"] == "mrta-instance/1"
