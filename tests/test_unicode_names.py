"""Odd names: a lone surrogate (JSON ``"\\udc80"``) in a name or id, and a file whose name is
not UTF-8, are refused at load with one line naming the field or the file (os.fsencode form),
instead of crashing ``mrta bench`` (UnicodeEncodeError in the store, 0 rows) or
``mrta simulate`` later. Real non-ASCII text, including characters beyond the BMP written as
a surrogate pair escape, is fine."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from mrta_opt.errors import InputError
from mrta_opt.instance import Instance
from mrta_opt.io import read_json, write_atomic
from mrta_opt.solution import Solution
from tests.cli_checks import expect_bad_input as bad

DATA = Path(__file__).parent / "data"
TINY = DATA / "tiny.json"


def _with(tmp_path: Path, name: str, edit) -> Path:
    doc = json.loads(TINY.read_text())
    edit(doc)
    path = tmp_path / name
    path.write_text(json.dumps(doc))  # ensure_ascii: a lone surrogate goes to the file as \udc80
    return path


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda d: d.update(name="bad\udc80"), "name"),
        (lambda d: d["tasks"][0].update(id="t\udc80"), "tasks[0].id"),
        (lambda d: d["robots"][1].update(id="\ud800A"), "robots[1].id"),
        (lambda d: d.update(resources=["r0", "r\udfff"]), "resources[1]"),
    ],
)
def test_lone_surrogates_in_names_and_ids_are_refused_naming_the_field(tmp_path, edit, field):
    path = _with(tmp_path, "s.json", edit)
    assert "\\ud" in path.read_text()
    with pytest.raises(InputError) as info:
        Instance.load(path)
    assert info.value.field == field and "lone surrogate" in str(info.value)
    assert str(info.value).isprintable()  # the message itself prints anywhere


def test_the_python_api_refuses_them_too():
    inst = Instance.load(TINY)
    with pytest.raises(InputError, match="^name: .*lone surrogate"):
        inst.replace(name="x\udc80")
    with pytest.raises(InputError, match=r"^tasks\[2\].id: "):
        inst.replace(task_ids=("T0", "T1", "\udc80", "T3"))
    with pytest.raises(InputError, match=r"^routes.A0\[0\]: "):
        Solution.from_dict({"format": "mrta-solution/1", "routes": {"A0": ["T\udc80"]}})


def test_real_unicode_and_surrogate_pairs_are_fine(tmp_path):
    path = tmp_path / "u.json"
    text = TINY.read_text().replace('"tiny-hand"', '"Z\\u00fcrich \\ud83d\\ude00"').replace('"T0"', '"T\\u2603"')
    path.write_text(text)
    inst = Instance.load(path)
    assert inst.name == "Zürich \U0001f600" and inst.task_ids[0] == "T☃"


def test_simulate_refuses_a_lone_surrogate_name(capsys, tmp_path):
    path = _with(tmp_path, "s.json", lambda d: d.update(name="bad\udc80"))
    out = tmp_path / "rec.json"
    bad(capsys, "simulate", path, "-o", out, words=["name", "lone surrogate"])
    assert not out.exists()


def test_bench_refuses_a_lone_surrogate_instance_with_one_line(capsys, tmp_path):
    folder = tmp_path / "set"
    folder.mkdir()
    _with(folder, "s.json", lambda d: d["tasks"][0].update(id="t\udc80"))
    db = tmp_path / "r.sqlite"
    bad(
        capsys,
        "bench",
        "--instances",
        folder,
        "--solvers",
        "greedy",
        "--executor",
        "inline",
        "--quiet",
        "--time-limit",
        "0.2",
        "--db",
        db,
        words=["tasks[0].id", "lone surrogate"],
    )
    assert not db.exists()


NON_UTF8 = b"\xff\xfe-set.json"


def test_a_non_utf8_file_name_is_refused_naming_its_bytes(tmp_path):
    path = Path(os.fsdecode(os.path.join(os.fsencode(tmp_path), NON_UTF8)))
    path.write_bytes(TINY.read_bytes())
    with pytest.raises(InputError) as info:
        read_json(path)
    assert str(info.value).startswith(repr(os.fsencode(path)) + ": file name is not UTF-8")
    with pytest.raises(InputError, match="not UTF-8"):
        write_atomic(path.with_name(path.name + ".out"), "{}")
    assert sorted(os.listdir(os.fsencode(tmp_path))) == [NON_UTF8]


def test_bench_refuses_a_folder_holding_a_non_utf8_file_name(capsys, tmp_path):
    # refused, not skipped: a set silently losing an instance is worse than one line to fix it
    folder = tmp_path / "set"
    folder.mkdir()
    (folder / "ok.json").write_bytes(TINY.read_bytes())
    with open(os.path.join(os.fsencode(folder), NON_UTF8), "wb") as fh:
        fh.write(TINY.read_bytes())
    db = tmp_path / "r.sqlite"
    bad(
        capsys,
        "bench",
        "--instances",
        folder,
        "--solvers",
        "greedy",
        "--executor",
        "inline",
        "--quiet",
        "--time-limit",
        "0.2",
        "--db",
        db,
        words=[r"\xff\xfe-set.json", "file name is not UTF-8"],
    )
    assert not db.exists()


def test_simulate_refuses_a_non_utf8_scenario_name(capsys, tmp_path):
    raw = os.path.join(os.fsencode(tmp_path), NON_UTF8)
    with open(raw, "wb") as fh:
        fh.write(TINY.read_bytes())
    bad(capsys, "simulate", os.fsdecode(raw), words=[r"\xff\xfe-set.json", "not UTF-8"])
