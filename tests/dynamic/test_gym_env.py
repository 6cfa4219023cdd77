"""The Gymnasium environment: checker, masked random rollouts, determinism, fixed instance lists."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mrta_opt.dynamic.gym_env  # noqa: F401  (registers mrta/Dynamic-v0)
from mrta_opt.dynamic.gym_env import ENV_ID, DynamicAllocationEnv
from mrta_opt.dynamic.policies import nearest_neighbour_order
from mrta_opt.dynamic.replay import replay
from mrta_opt.dynamic.scenario import staggered_arrivals
from mrta_opt.errors import InputError


def rollout(env, seed, rng):
    obs, info = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        mask = info["action_mask"]
        assert mask.shape == (env.max_tasks, env.max_robots + 1) and mask[:, 0].all()
        assert not mask[obs["task_mask"] == 0, 1:].any()  # only open tasks can be given
        assert not mask[:, 1:][:, obs["robot_mask"] == 0].any()  # only to allocable robots
        action = np.array([rng.choice(np.flatnonzero(row)) for row in mask])
        obs, reward, terminated, truncated, info = env.step(action)
        assert env.observation_space.contains(obs)
        total += reward
        steps += 1
        if terminated or truncated:
            return total, steps, info


def test_check_env_passes():
    check_env(DynamicAllocationEnv(max_robots=5, max_tasks=12), skip_render_check=True)


def test_make_by_id_and_random_masked_rollout_to_termination():
    env = gymnasium.make(ENV_ID, max_robots=6, max_tasks=16)
    rng = np.random.default_rng(0)
    for seed in range(3):
        total, steps, info = rollout(env.unwrapped, seed, rng)
        assert steps >= 1 and info["end_reason"] in ("all_tasks_done", "no_robots", "no_progress", "horizon")
        sim = env.unwrapped.sim
        assert total == pytest.approx(info["episode_return"])  # rewards sum to the episode return
        assert replay(
            env.unwrapped.instance, sim.events, seed=sim.seed, noise_std=sim.noise_std
        ).return_ == pytest.approx(total)


def test_reset_seed_is_deterministic_and_fixed_instances(make_instance):
    insts = [staggered_arrivals(make_instance(10, 4, seed=s), interval=3.0) for s in range(3)]
    env = DynamicAllocationEnv(instances=insts, max_robots=4, max_tasks=10, sequencer=nearest_neighbour_order)
    a = rollout(env, 11, np.random.default_rng(5))
    name_a = env.instance.name
    b = rollout(env, 11, np.random.default_rng(5))
    assert a[0] == b[0] and a[1] == b[1] and env.instance.name == name_a
    names = set()
    for s in range(12):
        env.reset(seed=s)
        names.add(env.instance.name)
    assert names == {i.name for i in insts}


def test_actions_on_masked_slots_are_ignored(make_instance):
    inst = make_instance(6, 2, seed=0)
    env = DynamicAllocationEnv(instances=[inst], max_robots=4, max_tasks=8)
    env.reset(seed=0)
    # every slot names robot slot 3 (empty): nothing is allocated, the episode cannot progress
    obs, reward, terminated, _, info = env.step(np.full(8, 4))
    assert terminated and reward == 0.0 and info["end_reason"] == "no_progress"
    # give every open task to robot 0: it serves what fits in the order the sequencer chose
    env.reset(seed=0)
    obs, reward, terminated, _, info = env.step(np.ones(8, int))
    assert info["episode_return"] == pytest.approx(reward)
    assert env.sim.metrics()["robots_deployed"] == 1


def test_instances_must_fit_the_padding(make_instance):
    with pytest.raises(InputError, match="exceed"):
        DynamicAllocationEnv(instances=[make_instance(10, 4)], max_robots=3, max_tasks=10)
    with pytest.raises(InputError, match="resources"):
        DynamicAllocationEnv(instances=[make_instance(5, 2, k=2)], num_resources=3)
    with pytest.raises(InputError, match="either"):
        DynamicAllocationEnv(instances=[make_instance(5, 2)], generator=lambda rng: None)


# ------------------------------------------------ registration on `import mrta_opt`, rendering
def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=Path(__file__).resolve().parents[2],
    )


def test_import_mrta_opt_registers_the_env_without_importing_gymnasium_or_the_simulator():
    proc = _python(
        "import sys, mrta_opt\n"
        "assert 'gymnasium' not in sys.modules, 'mrta_opt imported gymnasium'\n"
        "import gymnasium\n"
        "assert 'mrta/Dynamic-v0' in gymnasium.registry\n"
        "assert 'mrta_opt.dynamic.simulator' not in sys.modules, 'registration imported the simulator'\n"
        "env = gymnasium.make('mrta/Dynamic-v0', max_robots=3, max_tasks=6)\n"
        "env.reset(seed=0)\n"
        "print(type(env.unwrapped).__name__)\n"
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "DynamicAllocationEnv"
    # gymnasium first, then mrta_opt: registered at once
    proc = _python("import gymnasium, mrta_opt\nassert 'mrta/Dynamic-v0' in gymnasium.registry\n")
    assert proc.returncode == 0, proc.stderr


def test_import_mrta_opt_without_gymnasium_still_works():
    proc = _python(
        "import sys\nsys.modules['gymnasium'] = None\nimport mrta_opt\n"
        "from mrta_opt import Instance, evaluate\n"
        "try:\n    import gymnasium\nexcept ImportError:\n    print('no gymnasium')\n"
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "no gymnasium"


def test_rgb_array_render_returns_frames_that_follow_the_episode(make_instance):
    insts = [staggered_arrivals(make_instance(8, 3, seed=1), interval=2.0)]
    env = gymnasium.make(ENV_ID, instances=insts, max_robots=3, max_tasks=8, render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    first = env.render()
    assert isinstance(first, np.ndarray) and first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    assert first.shape[0] >= 200 and first.shape[1] >= 200 and first.std() > 0  # a picture, not a blank
    env.step(np.ones(8, int))  # robot slot 0 takes every open task: the map changes
    assert env.render().shape == first.shape and not np.array_equal(env.render(), first)
    assert DynamicAllocationEnv(max_robots=3, max_tasks=6).render() is None  # no render_mode: nothing
    with pytest.raises(InputError, match="render_mode"):
        DynamicAllocationEnv(max_robots=3, max_tasks=6, render_mode="human")


def test_check_env_with_render():
    check_env(gymnasium.make(ENV_ID, max_robots=4, max_tasks=8, render_mode="rgb_array").unwrapped)


# ------------------------------------------------ arguments and actions outside the spaces
@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(max_robots=0), "max_robots"),
        (dict(max_robots=-1), "max_robots"),
        (dict(max_robots="3"), "max_robots"),
        (dict(max_robots=True), "max_robots"),
        (dict(max_tasks=0), "max_tasks"),
        (dict(max_tasks=2.5), "max_tasks"),
        (dict(max_tasks=10**9), "max_tasks"),
        (dict(num_resources=-2), "num_resources"),
        (dict(num_resources=65), "num_resources"),
        (dict(noise_std=-1.0), "noise_std"),
        (dict(noise_std=float("nan")), "noise_std"),
        (dict(sequencer=None), "sequencer"),
        (dict(generator=3), "generator"),
        (dict(instances=[1]), "instances[0]"),
    ],
)
def test_bad_constructor_arguments_are_one_clear_error_naming_the_argument(kwargs, field):
    # before: numpy/gymnasium errors ("negative dimensions are not allowed", a ufunc type error,
    # a 33 GiB MemoryError) or none at all
    with pytest.raises(ValueError) as info:
        DynamicAllocationEnv(**kwargs)
    assert isinstance(info.value, InputError) and info.value.field == field, info.value


def test_zero_resources_is_a_working_env():
    # num_resources=0 used to draw K = 3 scenarios and refuse them ("3 resources, the env has 0")
    env = DynamicAllocationEnv(max_robots=3, max_tasks=5, num_resources=0)
    obs, info = env.reset(seed=0)
    assert env.instance.k == 0 and obs["robots"].shape == (3, 9) and obs["tasks"].shape == (5, 6)
    check_env(env, skip_render_check=True)


@pytest.mark.parametrize(
    "action, field, words",
    [
        ([4, 0, 0, 0, 0], "action[0]", "outside 0..3"),
        ([0, -1, 0, 0, 0], "action[1]", "outside 0..3"),
        ([0, 0, 0, 0, 0, 1], "action", "shape (5,)"),
        ([0, 0], "action", "shape (5,)"),
        ([[1, 0, 0, 0, 0]], "action", "shape (5,)"),
        ([0.5, 0, 0, 0, 0], "action", "integers"),
        (["1", "0", "0", "0", "0"], "action", "integers"),
        ([[1], [0, 0]], "action", "integers"),
    ],
)
def test_actions_outside_the_action_space_are_refused(action, field, words):
    # before: reinterpreted silently (truncated to max_tasks, fractions floored, 4 or -1 ignored)
    env = DynamicAllocationEnv(max_robots=3, max_tasks=5)
    env.reset(seed=0)
    events = len(env.sim.events)
    with pytest.raises(InputError) as info:
        env.step(action)
    assert info.value.field == field and words in str(info.value)
    assert len(env.sim.events) == events  # the episode did not move
    assert env.action_space.contains(np.zeros(5, np.int64))
    env.step(np.zeros(5, np.int64))  # a legal action still works
