"""The instance model: one test per class of bad input, and a lossless JSON round trip."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrta_opt.errors import InputError
from mrta_opt.instance import Instance
from mrta_opt.io import dumps, loads

DATA = Path(__file__).parent / "data"
BAD = DATA / "bad"


@pytest.fixture
def tiny() -> dict:
    return json.loads((DATA / "tiny.json").read_text())


def _error(data) -> InputError:
    with pytest.raises(InputError) as info:
        Instance.from_dict(data)
    return info.value


def test_tiny_fixture_loads():
    inst = Instance.load(DATA / "tiny.json")
    assert (inst.n, inst.m, inst.k) == (4, 2, 2)
    assert inst.robot_task_dist[0, 0] == 5.0 and inst.task_task_dist[0, 1] == 5.0
    assert inst.is_static


@pytest.mark.parametrize(
    "file, field, words",
    [
        ("wrong_format.json", "format", "mrta-instance/2"),
        ("missing_format.json", "format", "missing"),
        ("negative_capacity.json", "robots[1].capacity[0]", "negative"),
        ("ragged_demand.json", "tasks[2].demand", "expected 2 values, got 1"),
        ("duplicate_task_id.json", "tasks[1].id", "duplicate"),
        ("non_numeric_reward.json", "tasks[0].reward", "expected a number"),
        ("off_map.json", "tasks[3].position", "off the map"),
        ("k_mismatch.json", "robots[0].capacity", "expected 3 values, got 2"),
    ],
)
def test_bad_files_name_the_field(file, field, words):
    with pytest.raises(InputError) as info:
        Instance.load(BAD / file)
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}: ") and words in str(info.value)
    assert "\n" not in str(info.value)


def test_nan_literal_is_a_read_error():
    with pytest.raises(InputError, match="NaN"):
        Instance.load(BAD / "nan_literal.json")


def test_malformed_json_is_a_read_error():
    with pytest.raises(InputError, match=r"malformed JSON at line \d+ column \d+"):
        Instance.load(BAD / "malformed.json")


def test_missing_file():
    with pytest.raises(InputError, match="no such file"):
        Instance.load(DATA / "does-not-exist.json")


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_nan_and_inf_through_from_dict(tiny, value):
    tiny["tasks"][1]["reward"] = value
    err = _error(tiny)
    assert err.field == "tasks[1].reward" and "NaN or infinity" in str(err)
    tiny["tasks"][1]["reward"] = 8.0
    tiny["robots"][0]["position"][1] = value
    assert _error(tiny).field == "robots[0].position[1]"


def test_nan_in_arrays_rejected_by_constructor():
    inst = Instance.load(DATA / "tiny.json")
    with pytest.raises(InputError, match="reward: contains NaN"):
        inst.replace(reward=np.array([1.0, np.nan, 2.0, 3.0]))


@pytest.mark.parametrize(
    "where, key",
    [
        (("robots", 0), "activation_cost"),
        (("tasks", 2), "reward"),
        (("tasks", 0), "service_time"),
        (("robots", 1), "arrival_time"),
    ],
)
def test_negative_scalars(tiny, where, key):
    tiny[where[0]][where[1]][key] = -0.5
    err = _error(tiny)
    assert err.field == f"{where[0]}[{where[1]}].{key}" and "negative" in str(err)


def test_negative_demand(tiny):
    tiny["tasks"][3]["demand"] = [0, -1]
    assert _error(tiny).field == "tasks[3].demand[1]"


def test_ragged_vectors_name_the_field():
    base = json.loads((DATA / "tiny.json").read_text())
    base["resources"] = ["r0", "r1", "r2"]
    for r in base["robots"]:
        r["capacity"] = [1, 1, 1]
    for t in base["tasks"]:
        t["demand"] = [0, 0, 0]
    base["tasks"][3]["demand"] = [1, 2]
    assert str(_error(base)) == "tasks[3].demand: expected 3 values, got 2"
    base["tasks"][3]["demand"] = [1, 2, 3]
    base["robots"][0]["position"] = [1, 2, 3]
    assert str(_error(base)) == "robots[0].position: expected 2 values, got 3"


def test_k_mismatch_in_constructor():
    inst = Instance.load(DATA / "tiny.json")
    with pytest.raises(InputError, match=r"^demand: expected shape \(4, 2\)"):
        inst.replace(demand=np.ones((4, 3)))


def test_duplicate_robot_id(tiny):
    tiny["robots"][1]["id"] = "A0"
    err = _error(tiny)
    assert err.field == "robots[1].id" and "'A0'" in str(err)


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda d: d["tasks"][0].__setitem__("demand", "2,1"), "tasks[0].demand"),
        (lambda d: d["robots"][0].__setitem__("capacity", [5, True]), "robots[0].capacity[1]"),
        (lambda d: d.__setitem__("distance_cost", "1"), "distance_cost"),
        (lambda d: d["map"].__setitem__("width", None), "map.width"),
        (lambda d: d.__setitem__("return_to_start", "yes"), "return_to_start"),
        (lambda d: d.__setitem__("max_active_robots", 2.5), "max_active_robots"),
        (lambda d: d.__setitem__("distance_rounding", "ceil"), "distance_rounding"),
        (lambda d: d["tasks"][1].__setitem__("id", 7), "tasks[1].id"),
        (lambda d: d["tasks"].__setitem__(0, []), "tasks[0]"),
        (lambda d: d.__setitem__("resources", "r0,r1"), "resources"),
    ],
)
def test_non_numeric_and_wrong_types(tiny, mutate, field):
    mutate(tiny)
    assert _error(tiny).field == field


@pytest.mark.parametrize("missing", ["resources", "map", "robots", "tasks"])
def test_missing_required_field(tiny, missing):
    del tiny[missing]
    err = _error(tiny)
    assert err.field == missing and "missing" in str(err)


def test_missing_task_field(tiny):
    del tiny["tasks"][2]["reward"]
    assert _error(tiny).field == "tasks[2].reward"


@pytest.mark.parametrize("x, y", [(-0.01, 1), (1, 10.5), (10.001, 0)])
def test_positions_off_the_map(tiny, x, y):
    tiny["robots"][1]["position"] = [x, y]
    err = _error(tiny)
    assert err.field == "robots[1].position" and "off the map" in str(err)


def test_positions_on_the_border_are_allowed(tiny):
    tiny["robots"][1]["position"] = [10, 10]
    tiny["tasks"][0]["position"] = [0, 10]
    assert Instance.from_dict(tiny).m == 2


def test_not_an_object():
    assert "expected a JSON object" in str(_error([1, 2]))


def test_empty_task_list_is_valid(tiny):
    tiny["tasks"] = []
    inst = Instance.from_dict(tiny)
    assert inst.n == 0 and inst.demand.shape == (0, 2)
    assert inst.robot_task_dist.shape == (2, 0) and inst.task_task_dist.shape == (0, 0)
    again = Instance.from_dict(loads(dumps(inst.to_dict())))
    assert again.n == 0


def test_arrays_are_read_only():
    inst = Instance.load(DATA / "tiny.json")
    with pytest.raises(ValueError):
        inst.reward[0] = 99.0


# ------------------------------------------------------ unknown fields, extensions
@pytest.mark.parametrize(
    "where, key, hint",
    [
        ((), "distance_cst", "distance_cost"),
        (("map",), "widht", "width"),
        (("robots", 1), "activation_cst", "activation_cost"),
        (("tasks", 2), "rewrd", "reward"),
        (("tasks", 0), "priority", None),
    ],
)
def test_unknown_fields_are_errors_naming_them(tiny, where, key, hint):
    # issue 15 item 15: a misspelt optional field silently took its default ("optimal" at cost 0)
    obj = tiny
    for step in where:
        obj = obj[step]
    obj[key] = 1.0
    err = _error(tiny)
    path = "".join(f"[{w}]" if isinstance(w, int) else ("." if i else "") + w for i, w in enumerate(where))
    assert err.field == (f"{path}.{key}" if path else key) and "unknown field" in str(err)
    assert (f"did you mean {hint!r}" in str(err)) == (hint is not None) and "x-" in str(err)
    assert "\n" not in str(err)


def test_several_unknown_fields_are_all_named(tiny):
    tiny["robots"][0].update({"activation_cst": 3.0, "arival_time": 1.0, "colour": "red"})
    err = _error(tiny)
    assert err.field == "robots[0].activation_cst" and "arival_time" in str(err) and "colour" in str(err)


def test_extensions_are_ignored_and_not_validated(tiny):
    plain = Instance.from_dict(json.loads(json.dumps(tiny)))
    tiny["x-generator"] = {"tool": "elsewhere", "version": [1, "b", None]}
    tiny["map"]["x_units"] = "m"
    tiny["robots"][0]["x-colour"] = -1
    tiny["tasks"][3]["x_priority"] = "high"
    inst = Instance.from_dict(tiny)
    assert dumps(inst.to_dict()) == dumps(plain.to_dict())  # extensions are not kept on writing


def test_misspelt_activation_cost_is_refused_by_solve(tmp_path, tiny, capsys):
    from tests.cli_checks import expect_bad_input

    tiny["robots"][0]["activation_cst"] = tiny["robots"][0].pop("activation_cost")
    path = tmp_path / "typo.json"
    path.write_text(json.dumps(tiny))
    out = tmp_path / "sol.json"
    expect_bad_input(
        capsys,
        "solve",
        "--solver",
        "greedy",
        path,
        "-o",
        out,
        words=("robots[0].activation_cst", "unknown field", "activation_cost"),
    )
    assert not out.exists()


def test_formats_md_documents_every_field_the_parser_takes():
    from mrta_opt import fields
    from mrta_opt.instance import FIELDS, MAP_FIELDS, MAX_MAGNITUDE, MIN_SPEED, ROBOT_FIELDS, TASK_FIELDS
    from mrta_opt.solution import FIELDS as SOLUTION_FIELDS

    text = (Path(__file__).parent.parent / "FORMATS.md").read_text()
    for key in FIELDS + MAP_FIELDS + ROBOT_FIELDS + TASK_FIELDS + SOLUTION_FIELDS:
        assert f"`{key}`" in text or f'"{key}"' in text, key
    for prefix in fields.EXTENSION_PREFIXES:
        assert f"`{prefix}`" in text, prefix
    assert f"{MAX_MAGNITUDE:g}" in text and f"{MIN_SPEED:g}" in text


# --------------------------------------------------------------------- magnitudes
@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda d: [t.__setitem__("reward", 1e308) for t in d["tasks"]], "tasks[0].reward"),
        (lambda d: d["robots"][0].__setitem__("capacity", [1e30, 1]), "robots[0].capacity[0]"),
        (
            lambda d: (
                d.__setitem__("map", {"width": 1e308, "height": 1e308}),
                d["robots"][0].__setitem__("position", [1e308, 1e308]),
            ),
            "map.width",
        ),
        (lambda d: d["tasks"][2].__setitem__("demand", [0, 2e12]), "tasks[2].demand[1]"),
        (lambda d: d["robots"][1].__setitem__("activation_cost", 1e13), "robots[1].activation_cost"),
        (lambda d: d.__setitem__("distance_cost", 1e13), "distance_cost"),
        (lambda d: d.__setitem__("speed", 1e-300), "speed"),
        (lambda d: d.__setitem__("horizon", 1e300), "horizon"),
        (lambda d: d["tasks"][1].__setitem__("release_time", 1e13), "tasks[1].release_time"),
    ],
)
def test_magnitudes_beyond_the_limit_are_refused(tiny, mutate, field):
    # issue 15 item 16: finite values that overflow later (in sums, or OR-Tools' int64 cast)
    mutate(tiny)
    err = _error(tiny)
    assert err.field == field and "FORMATS.md" in str(err) and "\n" not in str(err)


def test_values_at_the_limit_are_accepted(tiny):
    from mrta_opt.instance import MAX_MAGNITUDE

    tiny["map"] = {"width": MAX_MAGNITUDE, "height": MAX_MAGNITUDE}
    tiny["robots"][1]["position"] = [MAX_MAGNITUDE, MAX_MAGNITUDE]
    tiny["robots"][1]["capacity"] = [MAX_MAGNITUDE, 2]
    tiny["tasks"][0]["reward"] = MAX_MAGNITUDE
    assert Instance.from_dict(tiny).robot_task_dist[1, 0] > MAX_MAGNITUDE  # legs may exceed it


def test_capacity_1e30_is_one_line_exit_2_not_an_ortools_abort(tmp_path, tiny):
    # ran OR-Tools into SIGABRT (exit 134) through a wrapped int64 cast; a subprocess, so that
    # the abort, were it to come back, fails this test instead of killing the test run
    import subprocess
    import sys

    tiny["robots"][0]["capacity"] = [1e30, 1e30]
    path = tmp_path / "cap.json"
    path.write_text(json.dumps(tiny))
    proc = subprocess.run(
        [sys.executable, "-m", "mrta_opt", "solve", "--solver", "ortools", "--time-limit", "1", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr[-500:]
    assert proc.stderr.count("\n") == 1 and "robots[0].capacity[0]" in proc.stderr


# --------------------------------------------------------------------- round trip
_num = st.floats(min_value=0.0, max_value=1e6, allow_nan=False, allow_infinity=False)


@st.composite
def instances(draw) -> Instance:
    n = draw(st.integers(0, 6))
    m = draw(st.integers(1, 4))
    k = draw(st.integers(1, 3))
    w = draw(st.floats(min_value=0.5, max_value=1e4))
    h = draw(st.floats(min_value=0.5, max_value=1e4))

    def arr(shape, elements=_num):
        size = int(np.prod(shape))
        return np.array(draw(st.lists(elements, min_size=size, max_size=size)), dtype=float).reshape(shape)

    def pos(count):
        xs = arr((count,), st.floats(0.0, w))
        ys = arr((count,), st.floats(0.0, h))
        return np.stack([xs, ys], axis=1).reshape(count, 2)

    dynamic = draw(st.booleans())
    return Instance(
        name=draw(st.text(max_size=8)),
        resources=tuple(f"res{x}" for x in range(k)),
        width=w,
        height=h,
        robot_ids=tuple(f"A{i}" for i in range(m)),
        robot_pos=pos(m),
        capacity=arr((m, k)),
        activation_cost=arr((m,)),
        task_ids=tuple(f"T{j}" for j in range(n)),
        task_pos=pos(n),
        demand=arr((n, k)),
        reward=arr((n,)),
        arrival_time=arr((m,)),
        release_time=arr((n,)),
        service_time=arr((n,)),
        distance_cost=draw(_num),
        distance_rounding=draw(st.sampled_from(["none", "nint"])),
        return_to_start=draw(st.booleans()),
        speed=draw(st.floats(min_value=0.01, max_value=100.0)),
        horizon=draw(st.one_of(st.none(), _num)) if dynamic else None,
        max_active_robots=draw(st.one_of(st.none(), st.integers(1, 5))) if dynamic else None,
    )


@settings(max_examples=60, deadline=None)
@given(instances())
def test_json_round_trip_is_lossless(inst):
    text = dumps(inst.to_dict())
    again = Instance.from_dict(loads(text))
    for name in (
        "robot_pos",
        "capacity",
        "activation_cost",
        "arrival_time",
        "task_pos",
        "demand",
        "reward",
        "release_time",
        "service_time",
        "robot_task_dist",
        "task_task_dist",
    ):
        np.testing.assert_array_equal(getattr(again, name), getattr(inst, name), err_msg=name)
    for name in (
        "name",
        "resources",
        "robot_ids",
        "task_ids",
        "width",
        "height",
        "distance_cost",
        "distance_rounding",
        "return_to_start",
        "speed",
        "horizon",
        "max_active_robots",
    ):
        assert getattr(again, name) == getattr(inst, name), name
    assert dumps(again.to_dict()) == text


def test_dump_and_load_file(tmp_path):
    inst = Instance.load(DATA / "tiny.json")
    inst.dump(tmp_path / "sub" / "x.json")
    assert (tmp_path / "sub" / "x.json").read_text() == dumps(inst.to_dict())
    assert not [p for p in (tmp_path / "sub").iterdir() if p.name.endswith(".tmp")]


def test_transposed_array_is_rejected_not_reshaped():
    inst = Instance.load(DATA / "tiny.json")  # capacity [2, 2] robots x 2 resources; demand [4, 2]
    with pytest.raises(InputError, match=r"^demand: expected shape \(4, 2\), got \(2, 4\)"):
        inst.replace(demand=inst.demand.T)
    flat = inst.replace(reward=list(inst.reward))  # a flat list of the right size is fine
    np.testing.assert_array_equal(flat.reward, inst.reward)
