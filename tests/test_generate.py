"""The generator: determinism, family shapes, the paper scenarios' defining properties,
instance sets with manifests, and the committed sets under instances/."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate_indices
from mrta_opt.generate import FAMILIES, generate, generate_set, idealized_witness, parse_seeds
from mrta_opt.instance import Instance
from mrta_opt.io import dumps

ROOT = Path(__file__).resolve().parents[1]
INSTANCES = ROOT / "instances"


def _sizes(family):
    f = FAMILIES[family]
    return dict(n=f.n, m=f.m, k=f.k)


@pytest.mark.parametrize("family", list(FAMILIES))
def test_same_arguments_same_bytes(family):
    a = dumps(generate(family, seed=3).to_dict())
    b = dumps(generate(family, seed=3, **_sizes(family)).to_dict())
    assert a == b
    assert dumps(generate(family, seed=4).to_dict()) != a


def test_global_rng_untouched():
    np.random.seed(123)
    before = np.random.random()
    np.random.seed(123)
    generate("uniform", n=10, m=3, seed=0)
    assert np.random.random() == before


def test_sizes_enter_the_seed():
    # (family, n, m, k, seed) seeds the stream: a different n is not a prefix of the same draw.
    a, b = generate("uniform", n=10, m=3, seed=0), generate("uniform", n=11, m=3, seed=0)
    assert not np.array_equal(a.task_pos[:10], b.task_pos[:10])


@pytest.mark.parametrize("family", list(FAMILIES))
def test_family_shape(family):
    inst = generate(family, seed=1)
    f = FAMILIES[family]
    assert (inst.n, inst.m, inst.k) == (f.n, f.m, f.k)
    assert inst.name == f"{family}-n{f.n}-m{f.m}-k{f.k}-s1"
    assert inst.task_ids == tuple(f"T{j}" for j in range(inst.n))
    assert inst.robot_ids == tuple(f"A{i}" for i in range(inst.m))
    # the Table 2 families set the distance cost as one of their calibrated knobs
    assert inst.distance_cost == getattr(f.options(), "distance_cost", 1.0)
    assert (inst.width, inst.height, inst.speed) == (20.0, 20.0, 1.0)
    assert not inst.return_to_start
    for pos in (inst.robot_pos, inst.task_pos):
        assert pos.min() >= 0 and pos.max() <= 20
    assert np.all(inst.demand == np.round(inst.demand)) and np.all(inst.capacity == np.round(inst.capacity))
    assert np.all(inst.demand.sum(1) > 0)
    assert np.all(inst.reward > 0) and np.all(inst.activation_cost > 0)
    # Every number is rounded to 2 decimals, so the JSON is short and stable.
    for arr in (inst.robot_pos, inst.task_pos, inst.reward, inst.activation_cost):
        assert np.allclose(arr, np.round(arr, 2), rtol=0, atol=1e-12)
    if family != "paper-idealized":  # there capacities follow the constructed partition
        # No robot is useless: each can carry the largest single demand of every resource.
        assert np.all(inst.capacity >= inst.demand.max(0))
    Instance.from_dict(json.loads(dumps(inst.to_dict())))  # valid on the way back in


@pytest.mark.parametrize("family", ["uniform", "clustered", "paper-static", "limited-robots"])
def test_static_families_are_static(family):
    assert generate(family, seed=0).is_static


def test_paper_static_fleet_is_heterogeneous():
    inst = generate("paper-static", seed=0)
    rich = inst.capacity.argmax(1)
    assert set(rich.tolist()) == {0, 1, 2}  # specialists of every type
    supply = inst.capacity.sum(0) / inst.demand.sum(0)
    assert np.all((supply > 0.75) & (supply < 1.15))


def test_limited_robots_is_task_abundant():
    inst = generate("limited-robots", seed=0)
    assert (inst.n, inst.m) == (50, 6)
    assert np.all(inst.demand.sum(0) > 2.0 * inst.capacity.sum(0))


def test_paper_dynamic_arrivals():
    inst = generate("paper-dynamic", seed=2)
    assert not inst.is_static and inst.n == 50
    times, counts = np.unique(inst.arrival_time, return_counts=True)
    assert times[0] == 0 and np.all(np.diff(times) == 30)
    assert np.all((counts[:-1] >= 2) & (counts[:-1] <= 3)) and 1 <= counts[-1] <= 3
    assert np.all(np.diff(inst.arrival_time) >= 0)  # robots listed in arrival order
    assert inst.horizon >= inst.arrival_time.max() + 150 and inst.max_active_robots == 6
    assert not inst.release_time.any()
    assert generate("paper-dynamic", seed=2, max_active=0).max_active_robots is None


def test_paper_table2_families_are_paper_static_and_dynamic_with_knobs():
    a = generate("paper-table2", seed=0)
    assert a.is_static and a.distance_cost == FAMILIES["paper-table2"].options().distance_cost
    # with 12 robots for 20 tasks the per-robot floor (the largest single demand) lifts the
    # fleet's capacity above the 0.9 share: capacity does not bind much here
    assert np.all(a.capacity.sum(0) >= 0.9 * a.demand.sum(0) - 1)
    assert np.all(a.capacity >= a.demand.max(0)) and len({tuple(c) for c in a.capacity.tolist()}) > 1
    b = generate("paper-table2-dynamic", seed=2)
    times, counts = np.unique(b.arrival_time, return_counts=True)
    assert times[0] == 0 and not b.is_static and b.max_active_robots is not None
    assert np.all((counts[:-1] >= 2) & (counts[:-1] <= 3))
    # every knob reaches the instance: demand shape, distance cost, scales
    c = generate(
        "paper-table2",
        seed=0,
        dominant_low=5,
        dominant_high=5,
        off_high=0,
        distance_cost=0.5,
        reward_low=1.0,
        reward_high=1.0,
        reward_per_unit=0.0,
    )
    assert np.all(c.demand.max(1) == 5) and np.all(c.demand.sum(1) == 5)
    assert c.distance_cost == 0.5 and np.all(c.reward == 1.0)
    assert generate("paper-table2", seed=0).to_dict() == a.to_dict()  # same seed, same instance


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(dominant_low=4, dominant_high=3), "options.dominant_low"),
        (dict(dominant_low=0), "options.dominant_low"),
        (dict(distance_cost=-1.0), "options.distance_cost"),
        (dict(off_high=-1), "options.off_high"),
    ],
)
def test_paper_table2_bad_knobs(kwargs, field):
    for family in ("paper-table2", "paper-table2-dynamic"):
        with pytest.raises(InputError) as info:
            generate(family, seed=0, **kwargs)
        assert info.value.field == field


@pytest.mark.parametrize("seed", range(5))
def test_paper_idealized_has_a_full_service_plan(seed):
    inst = generate("paper-idealized", seed=seed)
    assert (inst.n, inst.m, inst.k) == (20, 5, 4)
    witness = idealized_witness(seed=seed)
    ev = evaluate_indices(inst, witness)
    assert ev.feasible and ev.tasks_served == 20 and ev.objective > 0
    assert sorted(j for r in witness for j in r) == list(range(20))
    # Specialists A0..A3 are each richest in their own resource; A4 is the generalist.
    assert inst.capacity[:4].argmax(1).tolist() == [0, 1, 2, 3]
    general = witness[4]
    assert np.all(inst.demand[general] >= 3)  # broadly high demands
    # The lure: general tasks pay more than specialist ones.
    spec = [j for r in witness[:4] for j in r]
    assert inst.reward[general].min() > inst.reward[spec].max()


def test_paper_idealized_other_sizes_and_refusals():
    inst = generate("paper-idealized", n=12, m=4, k=3, seed=0)
    ev = evaluate_indices(inst, idealized_witness(n=12, m=4, k=3, seed=0))
    assert ev.feasible and ev.tasks_served == 12
    with pytest.raises(InputError, match="m = k \\+ 1"):
        generate("paper-idealized", n=20, m=5, k=3, seed=0)
    with pytest.raises(InputError, match="n >= 5"):
        generate("paper-idealized", n=3, m=5, seed=0)


def test_empty_and_single_task():
    assert generate("uniform", n=0, m=2, seed=0).n == 0
    assert generate("clustered", n=1, m=1, k=1, seed=0).n == 1


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(family="nope", n=5, m=2), "family"),
        (dict(family="uniform", n=-1, m=2), "n"),
        (dict(family="uniform", n=5, m=0), "m"),
        (dict(family="uniform", n=5, m=2, k=0), "k"),
        (dict(family="uniform", n=100_001, m=2), "n"),
        (dict(family="uniform", n=5.5, m=2), "n"),
        (dict(family="uniform", n=5, m=2, supply=0), "options.supply"),
        (dict(family="uniform", n=5, m=2, colour=1), "options.colour"),
        (dict(family="paper-dynamic", group_min=3, group_max=2), "options.group_max"),
        (dict(family="clustered", clusters=1.5), "options.clusters"),
    ],
)
def test_bad_arguments(kwargs, field):
    family = kwargs.pop("family")
    with pytest.raises(InputError) as info:
        generate(family, seed=0, **kwargs)
    assert info.value.field == field
    with pytest.raises(InputError):
        generate("uniform", n=5, m=2, seed=-1)


def test_options_change_the_instance():
    a = generate("uniform", n=20, m=4, seed=0)
    b = generate("uniform", n=20, m=4, seed=0, supply=0.5)
    assert b.capacity.sum() < a.capacity.sum()
    assert generate("clustered", n=20, m=4, seed=0, clusters=2.0).n == 20  # integral float is fine


@pytest.mark.parametrize("text, seeds", [("0-3", [0, 1, 2, 3]), ("5", [5]), ("0,2,5", [0, 2, 5]), ("0-1,7", [0, 1, 7])])
def test_parse_seeds(text, seeds):
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["", "a", "3-1", "1,1", "-2", "0-9999999"])
def test_parse_seeds_rejects(text):
    with pytest.raises(InputError):
        parse_seeds(text)


def test_generate_set_writes_files_and_manifest(tmp_path):
    out = tmp_path / "set"
    generate_set("uniform", 6, 2, 3, [0, 1], out)
    generate_set("clustered", 7, 2, 3, [0], out)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["format"] == "mrta-manifest/1"
    assert manifest["family"] == ["clustered", "uniform"] and len(manifest["parameters"]) == 2
    files = sorted(p.name for p in out.iterdir())
    assert files == [
        "clustered-n7-m2-k3-s0.json",
        "manifest.json",
        "uniform-n6-m2-k3-s0.json",
        "uniform-n6-m2-k3-s1.json",
    ]
    for e in manifest["instances"]:
        text = (out / e["file"]).read_text()
        assert hashlib.sha256(text.encode()).hexdigest() == e["sha256"]
        inst = Instance.load(out / e["file"])
        assert (inst.name, inst.n, inst.m, inst.k) == (e["name"], e["n"], e["m"], e["k"])
        assert text == dumps(generate(e["family"], n=e["n"], m=e["m"], k=e["k"], seed=e["seed"]).to_dict())
    before = (out / "manifest.json").read_bytes()
    generate_set("uniform", 6, 2, 3, [0, 1], out)  # idempotent
    assert (out / "manifest.json").read_bytes() == before


#: A child `mrta generate` that waits for its sibling, then is slow between reading the manifest
#: and writing it back (a pause before its first instance file), so without a lock both read
#: the same manifest and the second write loses the first's entries.
_SLOW_GENERATE = """
import sys, time
from pathlib import Path
import mrta_opt.generate as g
from mrta_opt.cli import main
me, other, seeds, out = sys.argv[1:5]
Path(me).touch()
while not Path(other).exists():
    time.sleep(0.01)
real, paused = g.write_atomic, []
def slow(*a, **k):
    if not paused:
        paused.append(1)
        time.sleep(1.5)
    return real(*a, **k)
g.write_atomic = slow
sys.exit(main(["generate", "--family", "uniform", "--n", "4", "--m", "2", "--seeds", seeds, "-o", out]))
"""


def test_concurrent_generate_into_one_folder_keeps_every_manifest_entry(tmp_path):
    import os
    import subprocess
    import sys

    out = tmp_path / "set"
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    a, b = tmp_path / "a.ready", tmp_path / "b.ready"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _SLOW_GENERATE, str(me), str(other), seeds, str(out)],
            env=env,
            stderr=subprocess.PIPE,
            text=True,
        )
        for me, other, seeds in ((a, b, "0-9"), (b, a, "10-19"))
    ]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    manifest = json.loads((out / "manifest.json").read_text())
    files = sorted(p.name for p in out.glob("*.json") if p.name != "manifest.json")
    assert len(files) == 20
    assert sorted(e["file"] for e in manifest["instances"]) == files
    assert sorted(s for c in manifest["parameters"] for s in c["seeds"]) == list(range(20))
    assert sorted(p.name for p in out.iterdir()) == sorted(files + ["manifest.json"])  # no lock or temp files left


def test_generate_set_bad_arguments_write_nothing(tmp_path):
    out = tmp_path / "set"
    with pytest.raises(InputError):
        generate_set("uniform", 6, 0, 3, [0], out)
    with pytest.raises(InputError):
        generate_set("uniform", 6, 2, 3, [], out)
    assert not out.exists()


# ------------------------------------------------------------ committed instance sets
SETS = [
    "tiny",
    "small",
    "mid",
    "paper-static",
    "paper-idealized",
    "limited-robots",
    "paper-dynamic",
    "paper-table2",
    "paper-table2-dynamic",
]


@pytest.mark.parametrize("name", SETS + ["cvrplib"])
def test_committed_set_matches_its_manifest(name):
    d = INSTANCES / name
    manifest = json.loads((d / "manifest.json").read_text())
    listed = {e["file"] for e in manifest["instances"]}
    on_disk = {p.name for p in d.glob("*.json")} - {"manifest.json", "best_known.json"}
    assert listed == on_disk and listed
    for e in manifest["instances"]:
        assert hashlib.sha256((d / e["file"]).read_bytes()).hexdigest() == e["sha256"], e["file"]


@pytest.mark.parametrize("name", SETS)
def test_committed_set_regenerates_byte_identically(name):
    manifest = json.loads((INSTANCES / name / "manifest.json").read_text())
    for e in manifest["instances"]:
        text = dumps(generate(e["family"], n=e["n"], m=e["m"], k=e["k"], seed=e["seed"]).to_dict())
        assert hashlib.sha256(text.encode()).hexdigest() == e["sha256"], e["file"]


def test_committed_sets_sizes():
    count = {n: len(json.loads((INSTANCES / n / "manifest.json").read_text())["instances"]) for n in SETS}
    assert count == {
        "tiny": 10,
        "small": 10,
        "mid": 8,
        "paper-static": 10,
        "paper-idealized": 10,
        "limited-robots": 10,
        "paper-dynamic": 10,
        "paper-table2": 10,
        "paper-table2-dynamic": 10,
    }
    tiny = [Instance.load(p) for p in (INSTANCES / "tiny").glob("*-s*.json")]
    assert all(i.n <= 10 for i in tiny)
    total = sum(p.stat().st_size for p in INSTANCES.rglob("*") if p.is_file())
    assert total < 5_000_000


def test_paper_table2_tied_puts_each_type_in_its_region():
    """paper-table2-tied: a task of type k (its dominant resource) and a robot rich in k lie in
    region k, a disc of radius `spread` on a ring about the map centre; the rest is paper-table2."""
    o = FAMILIES["paper-table2-tied"].options()
    inst = generate("paper-table2-tied", seed=3)
    ref = generate("paper-table2", seed=3)
    assert (inst.n, inst.m, inst.k) == (ref.n, ref.m, ref.k) and inst.is_static
    assert inst.distance_cost == ref.distance_cost
    k = inst.k
    angle = 2 * np.pi * np.arange(k) / k
    centres = 10.0 + o.ring * np.stack([np.cos(angle), np.sin(angle)], 1)
    kind = inst.demand.argmax(1)  # dominant demand >= 3 > off-type demand <= 2
    d_task = np.linalg.norm(inst.task_pos - centres[kind], axis=1)
    assert (d_task <= o.spread + 0.01).all()
    d_robot = np.linalg.norm(inst.robot_pos - centres[np.arange(inst.m) % k], axis=1)
    assert (d_robot <= o.spread + 0.01).all()
    # other regions are far: every task is nearer its own centre than any other
    others = np.linalg.norm(inst.task_pos[:, None] - centres[None], axis=2)
    assert (others.argmin(1) == kind).all()
    assert generate("paper-table2-tied", seed=3).to_dict() == inst.to_dict()


@pytest.mark.parametrize(
    "kwargs,field",
    [({"ring": 9.0}, "options.ring"), ({"spread": 0.0}, "options.spread"), ({"ring": -1.0}, "options.ring")],
)
def test_paper_table2_tied_bad_knobs(kwargs, field):
    with pytest.raises(InputError) as e:
        generate("paper-table2-tied", seed=0, **kwargs)
    assert e.value.field == field
