"""Snapshots: the open tasks as arrays (gathered from the simulator's task table or built from
the records), and the nearest policy against its plain per-robot definition."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mrta_opt.dynamic.policies import NearestPolicy
from mrta_opt.dynamic.scenario import random_scenario
from mrta_opt.dynamic.simulator import Simulator
from mrta_opt.tolerances import CAPACITY_TOL


def _episode_snapshots(inst, policy, limit=60):
    sim = Simulator(inst)
    snap, out = sim.reset(), []
    while snap is not None and len(out) < limit:
        out.append(snap)
        snap = sim.step(policy.allocate(snap))
    return out


def _scenario(seed, n=40, m=9, grid=False):
    rng = np.random.default_rng(seed)
    inst = random_scenario(rng, n=n, m=m, interval=4.0)
    if grid:  # integer points on a small grid: many equal distances, so ties decide
        inst = inst.replace(
            task_pos=rng.integers(0, 4, size=(n, 2)).astype(float),
            robot_pos=rng.integers(0, 4, size=(m, 2)).astype(float),
        )
    return inst.replace(release_time=np.sort(rng.uniform(0, 20, size=n)).round(1), service_time=np.full(n, 0.5))


def test_task_arrays_are_the_records_as_arrays():
    inst = _scenario(0)
    for snap in _episode_snapshots(inst, NearestPolicy(tasks_per_robot=2)):
        a = snap.task_arrays()
        assert a is snap.task_arrays()  # gathered once
        assert a.indices.tolist() == [t.index for t in snap.tasks]
        assert a.position.tolist() == [list(t.position) for t in snap.tasks]
        assert a.demand.tolist() == [list(t.demand) for t in snap.tasks]
        assert a.reward.tolist() == [t.reward for t in snap.tasks]
        assert a.demand.shape == (len(snap.tasks), inst.k)
        for arr in (a.indices, a.position, a.demand, a.reward):
            assert not arr.flags.writeable
            with pytest.raises(ValueError):
                arr[...] = 0
        hand = dataclasses.replace(snap, source=None)  # a snapshot made by hand: from the records
        assert hand == snap and hash(hand) == hash(snap) and repr(hand) == repr(snap)
        b = hand.task_arrays()
        assert np.array_equal(a.indices, b.indices) and np.array_equal(a.columns, b.columns)
        assert not b.position.flags.writeable and b.columns.flags.c_contiguous and a.columns.flags.c_contiguous
        positions = snap.task_positions()  # a fresh array, the caller's to change
        assert np.array_equal(positions, a.position) and positions.flags.writeable


def test_task_arrays_follow_a_snapshot_given_other_tasks():
    snap = _episode_snapshots(_scenario(1), NearestPolicy())[0]
    fewer = dataclasses.replace(snap, tasks=snap.tasks[::2])  # the source still names all the tasks
    assert fewer.task_arrays().indices.tolist() == [t.index for t in snap.tasks[::2]]
    assert dataclasses.replace(snap, tasks=()).task_arrays().demand.shape == (0, len(snap.resources))


def _reference_nearest(snapshot, tasks_per_robot):
    """NearestPolicy as first written: robot by robot, task by task, over all open tasks."""
    if not snapshot.tasks:
        return {}
    pos = np.array([t.position for t in snapshot.tasks], float).reshape(-1, 2)
    dem = np.array([t.demand for t in snapshot.tasks], float)
    free = np.ones(len(snapshot.tasks), bool)
    out = {}
    for r in snapshot.robots:
        here, rem, chosen = np.asarray(r.position, float), np.asarray(r.remaining, float), []
        for _ in range(tasks_per_robot):
            ok = free & (dem <= rem + CAPACITY_TOL).all(1)
            if not ok.any():
                break
            j = int(np.where(ok, ((pos - here) ** 2).sum(1), np.inf).argmin())
            free[j] = False
            rem, here = rem - dem[j], pos[j]
            chosen.append(snapshot.tasks[j].id)
        if chosen:
            out[r.id] = chosen
    return out


@pytest.mark.parametrize("grid", [False, True], ids=["uniform", "ties"])
@pytest.mark.parametrize("tasks_per_robot", [1, 2, 5])
def test_nearest_policy_is_its_plain_definition(tasks_per_robot, grid):
    policy, checked = NearestPolicy(tasks_per_robot=tasks_per_robot), 0
    for seed in range(4):
        # drive the episodes with the reference, so the snapshots do not depend on the policy tested
        reference = type("Reference", (), {"allocate": lambda self, s: _reference_nearest(s, tasks_per_robot)})()
        for snap in _episode_snapshots(_scenario(seed, grid=grid), reference):
            want = _reference_nearest(snap, tasks_per_robot)
            assert policy.allocate(snap) == want
            assert policy.allocate(dataclasses.replace(snap, source=None)) == want
            checked += len(snap.robots) > 1 and len(want) > 0
    assert checked >= 10  # rounds where robots competed for the tasks


def test_busy_views_are_the_robots_at_the_round_even_when_read_later():
    import copy
    import pickle

    from mrta_opt.dynamic.simulator import BUSY
    from mrta_opt.dynamic.snapshot import BusyView

    inst, policy = _scenario(2), NearestPolicy(tasks_per_robot=3)
    sim = Simulator(inst)
    snap, kept, moving = sim.reset(), [], 0
    while snap is not None:
        want = []
        for i in range(inst.m):
            st = sim.robot_state(i)
            if st.status == BUSY:
                want.append(
                    BusyView(
                        id=inst.robot_ids[i],
                        index=i,
                        position=st.position,
                        remaining=st.remaining,
                        tasks=tuple(inst.task_ids[j] for j in st.queue),
                    )
                )
                moving += st.position not in {tuple(p) for p in inst.task_pos.tolist()}
        twin = copy.copy(snap)  # copies made before the first read build the same views
        kept.append((snap, tuple(want), twin, pickle.loads(pickle.dumps(snap))))
        snap = sim.step(policy.allocate(snap))
    assert moving > 0 and sum(len(w) for _, w, _, _ in kept) > 20  # robots caught along their legs
    for snap, want, twin, thawed in kept:  # read after the episode moved on
        assert "busy" not in vars(snap)
        assert snap.busy == want and snap.busy is snap.busy
        assert twin.busy == want and thawed.busy == want and twin == snap
    with pytest.raises(AttributeError, match="no attribute 'bsuy'"):
        kept[0][0].bsuy  # noqa: B018


def test_nearest_policy_memory_holds_across_interleaved_episodes_and_skipped_rounds():
    """The policy remembers the robots it gave nothing between rounds of one simulator; that
    must not leak across simulators, across rounds it did not decide, or across rounds a
    robot spent queued behind the active-robot limit."""
    rng = np.random.default_rng(5)
    for tasks_per_robot in (1, 3):
        policy = NearestPolicy(tasks_per_robot=tasks_per_robot)
        sims = []
        for seed in range(3):
            inst = _scenario(seed, n=30, m=8, grid=seed == 1)
            if seed == 2:
                inst = inst.replace(max_active_robots=3)
            sims.append(Simulator(inst))
        snaps = [sim.reset() for sim in sims]
        decided = 0
        while any(s is not None for s in snaps):
            k = int(rng.integers(len(sims)))  # the episodes advance in a random interleaving
            if snaps[k] is None:
                continue
            want = _reference_nearest(snaps[k], tasks_per_robot)
            if rng.random() < 0.3:  # a round the policy does not decide (someone else hands out tasks)
                mine = want = dict(list(want.items())[:1])
            else:
                mine = policy.allocate(snaps[k])
                decided += 1
            assert mine == want
            snaps[k] = sims[k].step(mine)
        assert decided > 30
