"""Outputs that cannot be written (disk full, permission denied, read-only file system) in any
command: one line naming the file, exit 2, no traceback, and nothing half-written (the atomic
writers leave the old file, or none, and no temporary file). Tests run as root, whom chmod
does not stop, so a full disk is simulated: ``os.fsync`` / ``os.replace`` raising ENOSPC,
``/dev/full``, or a SQLite store capped by ``max_page_count``."""

from __future__ import annotations

import errno
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from mrta_opt.cli import main
from mrta_opt.errors import InputError
from mrta_opt.io import write_atomic
from tests.cli_checks import expect_bad_input as bad

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data"
TINY = DATA / "tiny.json"
FULL = os.strerror(errno.ENOSPC)  # "No space left on device"


def _disk_full(*args, **kwargs):
    raise OSError(errno.ENOSPC, FULL)


@pytest.fixture
def full_disk(monkeypatch):
    """Every atomic write fails as on a full disk: when its data is flushed to the device."""
    monkeypatch.setattr(os, "fsync", _disk_full)


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("where", ["fsync", "replace"])
def test_write_atomic_on_a_full_disk_keeps_the_old_file_and_leaves_no_temp(tmp_path, monkeypatch, where):
    target = tmp_path / "out.json"
    target.write_text("old\n")
    monkeypatch.setattr(os, where, _disk_full)
    with pytest.raises(InputError) as info:
        write_atomic(target, "new\n")
    assert str(info.value) == f"{target}: cannot write ({FULL})"
    monkeypatch.undo()
    assert target.read_text() == "old\n" and leftovers(tmp_path) == ["out.json"]


def test_solve_on_a_full_disk(capsys, tmp_path, full_disk):
    out = tmp_path / "sol.json"
    bad(
        capsys,
        "solve",
        TINY,
        "--solver",
        "greedy",
        "--time-limit",
        "1",
        "-o",
        out,
        words=[str(out), f"cannot write ({FULL})"],
    )
    assert leftovers(tmp_path) == []


def test_generate_on_a_full_disk_leaves_no_unlisted_instances(capsys, tmp_path, monkeypatch):
    out = tmp_path / "set"
    assert main(["generate", "--family", "uniform", "--n", "4", "--m", "2", "--seeds", "0", "-o", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    calls = []

    def full_after_one(fd):  # the disk fills after the first new instance file
        calls.append(fd)
        if len(calls) > 1:
            _disk_full()

    monkeypatch.setattr(os, "fsync", full_after_one)
    bad(
        capsys,
        "generate",
        "--family",
        "uniform",
        "--n",
        "4",
        "--m",
        "2",
        "--seeds",
        "1-3",
        "-o",
        out,
        words=[f"cannot write ({FULL})"],
    )
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # manifest and files as they were


def test_simulate_record_on_a_full_disk(capsys, tmp_path, full_disk):
    out = tmp_path / "rec.json"
    bad(capsys, "simulate", TINY, "--policy", "nearest", "-o", out, words=[str(out), f"cannot write ({FULL})"])
    bad(capsys, "simulate", TINY, "--policy", "nearest", "-o", out, "--events-jsonl", words=[f"cannot write ({FULL})"])
    assert leftovers(tmp_path) == []


def test_events_jsonl_is_removed_when_its_record_cannot_be_written(capsys, tmp_path, monkeypatch):
    real, calls = os.fsync, []

    def full_on_second(fd):  # the event log fits, the record after it does not
        calls.append(fd)
        if len(calls) > 1:
            _disk_full()
        real(fd)

    monkeypatch.setattr(os, "fsync", full_on_second)
    bad(
        capsys,
        "simulate",
        TINY,
        "--policy",
        "nearest",
        "-o",
        tmp_path / "rec.json",
        "--events-jsonl",
        words=["rec.json", f"cannot write ({FULL})"],
    )
    assert leftovers(tmp_path) == []


def test_import_vrplib_set_on_a_full_disk_leaves_nothing(capsys, tmp_path, monkeypatch):
    from tests.conftest import CVRPLIB

    real, calls = os.fsync, []

    def full_after_two(fd):
        calls.append(fd)
        if len(calls) > 2:
            _disk_full()
        real(fd)

    monkeypatch.setattr(os, "fsync", full_after_two)
    out = tmp_path / "set"
    bad(
        capsys,
        "import-vrplib",
        CVRPLIB / "P-n16-k8.vrp",
        CVRPLIB / "P-n19-k2.vrp",
        CVRPLIB / "E-n22-k4.vrp",
        "--out-dir",
        out,
        words=[f"cannot write ({FULL})"],
    )
    assert not out.exists() or leftovers(out) == []


def test_stdout_on_a_full_disk_is_one_line():
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    with open("/dev/full", "w") as full:
        done = subprocess.run(
            [sys.executable, "-m", "mrta_opt", "solve", str(TINY), "--solver", "greedy", "--time-limit", "1"],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
        )
    assert done.returncode == 2, done.stderr
    assert done.stderr == f"mrta: error: <stdout>: cannot write ({FULL})\n"


def test_bench_store_filling_mid_run_is_one_line(capsys, tmp_path, monkeypatch):
    real = sqlite3.connect

    def small_disk(*args, **kwargs):  # the store's file system holds a few pages only
        conn = real(*args, **kwargs)
        conn.execute("PRAGMA max_page_count = 12")
        return conn

    monkeypatch.setattr(sqlite3, "connect", small_disk)
    capsys.readouterr()
    code = main(
        [
            "bench",
            "--instances",
            str(ROOT / "instances" / "small"),
            "--solvers",
            "greedy",
            "--seeds",
            "0-1",
            "--time-limit",
            "0.2",
            "--executor",
            "inline",
            "--db",
            str(tmp_path / "r.sqlite"),
            "--quiet",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2, err
    # the bench's own progress line first, then the one error line (no chained tracebacks)
    assert (
        "Traceback" not in err
        and err.splitlines()[-1] == "mrta: error: results store: cannot write (database or disk is full)"
    ), err
    assert sum(ln.startswith("mrta: error") for ln in err.splitlines()) == 1, err


@pytest.mark.parametrize("command", ["report", "train", "bench", "solve", "generate", "simulate"])
def test_any_command_os_error_is_one_line(capsys, monkeypatch, command):
    # whatever a command writes (report folders, checkpoints, stores), an OSError that escapes
    # it is one line naming the file: the handler is in mrta_opt/cli.py, for every command
    import importlib

    module = importlib.import_module(f"mrta_opt.commands.{command}")

    def run(args):
        raise OSError(errno.ENOSPC, FULL, "/data/out/thing")

    monkeypatch.setattr(module, "run", run)
    parser_args = {
        "report": ["--db", "x", "-o", "y"],
        "train": ["--config", "c", "-o", "d"],
        "bench": ["--instances", "x"],
        "solve": ["x", "--solver", "greedy"],
        "generate": ["--family", "uniform", "-o", "d"],
        "simulate": ["x"],
    }[command]
    bad(capsys, command, *parser_args, words=[f"/data/out/thing: cannot write ({FULL})"])


def test_permission_denied_on_a_path_under_proc(capsys):
    # root writes anywhere chmod allows; /proc refuses even root
    bad(
        capsys,
        "solve",
        TINY,
        "--solver",
        "greedy",
        "--time-limit",
        "1",
        "-o",
        "/proc/mrta-test/sol.json",
        words=["/proc/mrta-test/sol.json", "cannot write"],
    )


def test_a_legal_245_byte_output_name_is_written(tmp_path):
    out = tmp_path / ("a" * 240 + ".json")  # 245 bytes: within the 255-byte limit on a name
    assert main(["solve", str(TINY), "--solver", "greedy", "--time-limit", "1", "-o", str(out)]) == 0
    assert out.is_file() and leftovers(tmp_path) == [out.name]
