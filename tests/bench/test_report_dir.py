"""The report's output folder (issue 15): only a folder of report files is ever replaced, the
results store never, and a symbolic link at --out stays a link to the new report."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from mrta_opt.bench.report import write_dir
from mrta_opt.cli import main
from mrta_opt.errors import InputError
from tests.cli_checks import expect_bad_input as bad

TINY = Path(__file__).resolve().parents[1] / "data" / "tiny.json"


def _bench(db, *extra):
    return [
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
        *extra,
    ]


@pytest.fixture
def store(tmp_path):
    db = tmp_path / "r.sqlite"
    assert main(_bench(db)) == 0
    return db


def test_report_refuses_an_out_folder_holding_its_db(tmp_path, store, capsys):
    rep = tmp_path / "rep"
    assert main(["report", "--db", str(store), "--out", str(rep), "--no-bounds"]) == 0
    inside = rep / "results.sqlite"
    inside.write_bytes(store.read_bytes())  # the store kept beside report.md
    bad(capsys, "report", "--db", inside, "--out", rep, "--no-bounds", words=(str(rep), "results store"))
    assert inside.read_bytes() == store.read_bytes()
    # even spelled another way, and even when the folder is not a report yet
    other = tmp_path / "fresh"
    other.mkdir()
    (other / "r.sqlite").write_bytes(store.read_bytes())
    bad(
        capsys,
        "report",
        "--db",
        other / "sub" / ".." / "r.sqlite",
        "--out",
        other,
        "--no-bounds",
        words=("results store",),
    )
    assert (other / "r.sqlite").is_file()


def test_report_refuses_a_report_folder_holding_other_files(tmp_path, store, capsys):
    rep = tmp_path / "rep"
    assert main(["report", "--db", str(store), "--out", str(rep), "--no-bounds"]) == 0
    (rep / "notes.txt").write_text("keep me")
    (rep / "drafts").mkdir()
    bad(capsys, "report", "--db", store, "--out", rep, "--no-bounds", words=(str(rep), "drafts", "notes.txt"))
    assert (rep / "notes.txt").read_text() == "keep me" and (rep / "drafts").is_dir()
    (rep / "notes.txt").unlink()
    (rep / "drafts").rmdir()
    assert main(["report", "--db", str(store), "--out", str(rep), "--no-bounds"]) == 0  # a pure report: replaced
    with pytest.raises(InputError, match="linked.png"):  # a link is not a report file, even named like one
        os.symlink(tmp_path / "elsewhere.png", rep / "linked.png")
        write_dir(rep, {"report.md": b"x"})


def test_bench_report_into_the_folder_of_its_db_is_refused_before_the_sweep(tmp_path, capsys):
    rep = tmp_path / "rep"
    bad(capsys, *_bench(rep / "results.sqlite", "--report", str(rep)), words=(str(rep), "results store"))
    assert not rep.exists()  # nothing ran, nothing was created


def test_report_out_symlink_stays_a_link_and_leaves_no_old_link(tmp_path, store, capsys):
    real = tmp_path / "reports" / "2026-12-15"
    link = tmp_path / "reports" / "latest"
    assert main(["report", "--db", str(store), "--out", str(real), "--no-bounds"]) == 0
    os.symlink(real.name, link)
    (real / "report.md").write_text((real / "report.md").read_text() + "\nan old line\n")
    assert main(["report", "--db", str(store), "--out", str(link), "--no-bounds"]) == 0
    assert link.is_symlink() and os.readlink(link) == real.name
    assert "an old line" not in (real / "report.md").read_text()  # replaced through the link
    assert sorted(p.name for p in link.parent.iterdir()) == ["2026-12-15", "latest"]  # no .old link left
