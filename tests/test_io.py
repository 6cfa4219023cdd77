"""Reading and writing files (mrta_opt/io.py, mrta_opt/limits.py) against hostile input
(issue 15): outputs that are devices, pipes or the input itself, JSON that is too deep, too
long or too large, instances beyond the size limits. Each is one line and exit 2, or the
output lands where it should, and nothing else is touched."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from mrta_opt.errors import InputError
from mrta_opt.fields import number, typed
from mrta_opt.instance import Instance
from mrta_opt.io import loads, read_json, write_atomic
from mrta_opt.limits import ENV_MAX_INPUT_BYTES, MAX_ROBOTS, MAX_TASKS
from tests.cli_checks import expect_bad_input as bad

DATA = Path(__file__).parent / "data"
TINY = DATA / "tiny.json"


# ---------------------------------------------------------------- 5: non-regular outputs
def test_write_atomic_writes_through_a_link_to_dev_null_in_place(tmp_path):
    link = tmp_path / "out.json"
    link.symlink_to("/dev/null")
    write_atomic(link, "{}\n")
    assert link.is_symlink()  # renaming over it would have made it a regular file
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_write_atomic_into_dev_full_is_one_line(tmp_path, capsys):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    link = tmp_path / "full.json"
    link.symlink_to("/dev/full")
    bad(
        capsys,
        "solve",
        TINY,
        "--solver",
        "greedy",
        "--time-limit",
        "0.2",
        "-o",
        link,
        words=(str(link), "cannot write"),
    )
    assert link.is_symlink()


def test_write_atomic_feeds_a_fifo_instead_of_replacing_it(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    write_atomic(fifo, "through the pipe\n")
    reader.join(timeout=10)
    assert got == [b"through the pipe\n"]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_output_to_dev_stdout_goes_to_stdout(tmp_path):
    link = tmp_path / "stdout.json"
    link.symlink_to("/dev/stdout")
    code = f"from mrta_opt.io import write_atomic; write_atomic({str(link)!r}, 'to stdout\\n')"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "to stdout\n" and link.is_symlink()


def test_output_to_a_descriptor_on_a_regular_file_writes_that_file(tmp_path):
    # `mrta solve ... -o /dev/stdout > out.json`: the link leads to fd 1 of the process, a
    # regular file; renaming over the link would replace the link and leave out.json empty
    link = tmp_path / "fd1"
    link.symlink_to("/proc/self/fd/1")
    out = tmp_path / "out.json"
    out.write_text("kept\n")
    code = f"from mrta_opt.io import write_atomic; write_atomic({str(link)!r}, 'appended\\n')"
    with open(out, "a") as fh:  # as a shell's >> opens it
        proc = subprocess.run([sys.executable, "-c", code], stdout=fh, stderr=subprocess.PIPE, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert out.read_text() == "kept\nappended\n" and link.is_symlink()


# ---------------------------------------------------------------- 4: -o naming the input
def test_output_naming_the_input_is_refused(tmp_path, capsys):
    inst = tmp_path / "inst.json"
    inst.write_bytes(TINY.read_bytes())
    alias = tmp_path / "alias.json"
    os.link(inst, alias)  # the same file under another name
    before = inst.read_bytes()
    bad(capsys, "solve", inst, "--solver", "greedy", "--time-limit", "0.2", "-o", inst, words=("-o", "instance"))
    bad(capsys, "solve", inst, "--solver", "greedy", "--time-limit", "0.2", "-o", alias, words=("-o", "instance"))
    bad(
        capsys,
        "simulate",
        inst,
        "--policy",
        "nearest",
        "-o",
        tmp_path / "sub" / ".." / "inst.json",
        words=("-o", "scenario"),
    )
    events = tmp_path / "rec.events.jsonl"
    os.link(inst, events)
    bad(
        capsys,
        "simulate",
        inst,
        "--policy",
        "nearest",
        "--events-jsonl",
        "-o",
        tmp_path / "rec.json",
        words=("--events-jsonl", "scenario"),
    )
    assert inst.read_bytes() == before and not (tmp_path / "rec.json").exists()


def test_import_vrplib_output_naming_its_input_is_refused(tmp_path, capsys):
    vrp = tmp_path / "A-n3-k1.vrp"
    vrp.write_text(_vrp("A-n3-k1"))
    before = vrp.read_bytes()
    bad(capsys, "import-vrplib", vrp, "-o", vrp, words=("-o", "input"))
    assert vrp.read_bytes() == before


# ---------------------------------------------------------------- 6: NAME of a .vrp file
def _vrp(name: str) -> str:
    return (
        f"NAME : {name}\nTYPE : CVRP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\nCAPACITY : 10\n"
        "NODE_COORD_SECTION\n1 0 0\n2 3 4\n3 6 8\nDEMAND_SECTION\n1 0\n2 4\n3 5\n"
        "DEPOT_SECTION\n1\n-1\nEOF\n"
    )


@pytest.mark.parametrize(
    "name, why",
    [
        ("../../escaped-k1", "separator"),
        ("{tmp}/absolute-k1", "separator"),
        ("..-k1", "'..'"),
        ("sub\\\\dir-k1", "separator"),
        (".hidden-k1", "hidden"),
    ],
)
def test_vrplib_name_cannot_leave_the_out_dir(tmp_path, capsys, name, why):
    vrp = tmp_path / "in" / "x.vrp"
    vrp.parent.mkdir()
    vrp.write_text(_vrp(name.format(tmp=tmp_path)))
    out = tmp_path / "a" / "b" / "out"
    bad(capsys, "import-vrplib", vrp, "--out-dir", out, words=("NAME", why))
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == ["in", "in/x.vrp"]


def test_vrplib_plain_name_still_imports(tmp_path):
    from mrta_opt.vrplib_import import import_set

    vrp = tmp_path / "x.vrp"
    vrp.write_text(_vrp("A-n3-k1"))
    import_set([vrp], tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["A-n3-k1.json", "manifest.json"]


# ---------------------------------------------------------------- 16: JSON that crashes the parser
def test_json_that_breaks_the_parser_is_one_line(tmp_path, capsys):
    f = tmp_path / "bad.json"
    f.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(InputError, match="nested too deeply"):
        loads(f.read_text())
    bad(capsys, "solve", f, "--solver", "greedy", "-o", tmp_path / "s.json", words=(str(f), "nested too deeply"))
    assert not (tmp_path / "s.json").exists()


@pytest.mark.parametrize("number_text", ["7" * 5000, "1" + "0" * 400, "-" + "9" * 310, "1e400"])
def test_numbers_beyond_the_float_range_name_their_field(tmp_path, capsys, number_text):
    # an integer of 5000 digits once crashed int(); one beyond every float now reads as
    # infinity, like 1e400, so the field holding it is named
    assert loads('{"x": ' + number_text + "}")["x"] in (float("inf"), float("-inf"))
    f = tmp_path / "big.json"
    f.write_text(TINY.read_text().replace('"reward": 8.0', '"reward": ' + number_text))
    bad(
        capsys,
        "solve",
        f,
        "--solver",
        "greedy",
        "-o",
        tmp_path / "s.json",
        words=("tasks[1].reward", "NaN or infinity", "beyond the float range"),
    )
    assert not (tmp_path / "s.json").exists()


def test_integers_beyond_any_float_are_field_errors():
    with pytest.raises(InputError, match="tasks.reward: number out of range"):
        number(10**400, "tasks.reward")
    with pytest.raises(InputError, match="params.w: number out of range"):
        typed(10**400, "float", "params.w")
    data = json.loads(TINY.read_text())
    data["tasks"][0]["reward"] = 10**400  # through the Python API, not the JSON reader
    with pytest.raises(InputError, match=r"tasks\[0\].reward"):
        Instance.from_dict(data)


# ---------------------------------------------------------------- 18: input sizes
def test_file_size_cap_refuses_big_files_and_endless_devices(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv(ENV_MAX_INPUT_BYTES, str(TINY.stat().st_size - 1))
    bad(capsys, "solve", TINY, "--solver", "greedy", words=(str(TINY), "input limit", ENV_MAX_INPUT_BYTES))
    monkeypatch.setenv(ENV_MAX_INPUT_BYTES, str(2**20))
    bad(capsys, "solve", "/dev/zero", "--solver", "greedy", words=("/dev/zero", "input limit of 1 MiB"))
    monkeypatch.setenv(ENV_MAX_INPUT_BYTES, "lots")
    bad(capsys, "solve", TINY, "--solver", "greedy", words=(ENV_MAX_INPUT_BYTES,))
    monkeypatch.delenv(ENV_MAX_INPUT_BYTES)
    assert read_json(TINY)["format"] == "mrta-instance/1"  # the default cap is generous


def test_instances_beyond_the_size_limits_are_refused_at_load(tmp_path, capsys):
    data = json.loads(TINY.read_text())
    task = data["tasks"][0]
    data["tasks"] = [dict(task, id=f"T{j}") for j in range(MAX_TASKS + 1)]
    big = tmp_path / "big.json"
    big.write_text(json.dumps(data))
    bad(capsys, "solve", big, "--solver", "greedy", words=("tasks", f"{MAX_TASKS + 1} tasks", str(MAX_TASKS)))
    data["tasks"] = [task]
    data["robots"] = [dict(data["robots"][0], id=f"A{i}") for i in range(MAX_ROBOTS + 1)]
    big.write_text(json.dumps(data))
    bad(capsys, "solve", big, "--solver", "greedy", words=("robots", str(MAX_ROBOTS)))


def test_the_generator_stops_at_the_load_limits_and_its_largest_instance_loads(tmp_path, capsys):
    from mrta_opt.cli import main

    bad(
        capsys, "generate", "--family", "uniform", "--n", MAX_TASKS + 1, "--m", 2, "--out", tmp_path / "x", words=("n",)
    )
    out = tmp_path / "big"
    assert (
        main(["generate", "--family", "uniform", "--n", str(MAX_TASKS), "--m", str(MAX_ROBOTS), "--out", str(out)]) == 0
    )
    (f,) = [p for p in out.glob("*.json") if p.name != "manifest.json"]
    inst = Instance.load(f)
    assert (inst.n, inst.m) == (MAX_TASKS, MAX_ROBOTS)
