"""Gymnasium environment over the dynamic simulator: one step = one allocation round.

``import mrta_opt`` registers ``mrta/Dynamic-v0`` (as does importing this module, or
``gymnasium.make("mrta_opt:mrta/Dynamic-v0")``)::

    import gymnasium, mrta_opt
    env = gymnasium.make("mrta/Dynamic-v0", max_robots=8, max_tasks=32, render_mode="rgb_array")

Observation (a dict, padded to ``max_robots`` robot slots and ``max_tasks`` task slots; slot i
is the instance's robot i, slot j its task j):

- ``robots`` ``[max_robots, 3 + K + 6]`` float32: x / width, y / height, remaining
  resources / the fleet's largest capacity per resource (K values), activation cost / scale,
  then flags allocable, standby, deployed, busy, present (arrived and not gone), idle.
  Robots not arrived yet or gone are all zeros.
- ``robot_mask`` ``[max_robots]`` int8: 1 where the robot is allocable this round.
- ``tasks`` ``[max_tasks, 3 + K + 3]`` float32: x, y (normalised), demand / largest capacity
  (K, clipped to 1), reward / scale, then flags open, held, done. Unreleased tasks are all zeros.
- ``task_mask`` ``[max_tasks]`` int8: 1 where the task is open (released, nobody holds it).
- ``time`` ``[1]`` float32: simulation time.

``scale`` is the instance's largest reward or activation cost, so rewards and costs share
a unit. Action: ``MultiDiscrete([max_robots + 1] * max_tasks)``: for task slot j, 0 = leave
it, i = give it to robot slot i − 1 (the Global Allocation output of paper eq. 7 with a
"none" choice). An action outside that space (another shape, a fraction, a choice beyond the
robot slots) raises :class:`~mrta_opt.errors.InputError` naming it; inside it, entries for
masked tasks or non-allocable robots are ignored (treated as 0);
``info["action_mask"]`` ``[max_tasks, max_robots + 1]`` marks the choices that are open and
fit the robot's remaining resources. Each robot's tasks are ordered by ``sequencer``
(default: cheapest insertion). Reward = change of the episode return (eq. 4) during the
step; the episode terminates when the simulator ends (``info["end_reason"]``).

Instances come from ``instances`` (a fixed list; ``reset`` picks one with the env's seeded
``np_random``), from ``generator(np_random) -> Instance``, or, with neither, from
:func:`~mrta_opt.dynamic.scenario.random_scenario` sized to the padding;
``reset(options={"instance": inst})`` plays a given one. The simulator's seed (consumption
noise) is drawn from ``np_random`` too, so ``reset(seed=s)`` fixes the whole episode.

``render_mode="rgb_array"``: :meth:`render` returns the current map as a ``[H, W, 3]`` uint8
frame (:func:`mrta_opt.dynamic.render.frame`: tasks by status, robots and the paths of the
tasks they hold, clock and return).
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import gymnasium
import numpy as np
from gymnasium import spaces

from mrta_opt.dynamic.policies import cheapest_insertion_order
from mrta_opt.dynamic.scenario import random_scenario
from mrta_opt.dynamic.simulator import BUSY, DONE, GONE, HELD, IDLE, OPEN, PENDING, STANDBY, Simulator
from mrta_opt.dynamic.snapshot import Snapshot
from mrta_opt.errors import InputError
from mrta_opt.evaluator import CAPACITY_TOL
from mrta_opt.fields import integer, number
from mrta_opt.instance import Instance
from mrta_opt.limits import MAX_RESOURCES, MAX_ROBOTS, MAX_TASKS

ENV_ID = "mrta/Dynamic-v0"
Sequencer = Callable[[Snapshot, Any, Sequence[Any]], list]


class DynamicAllocationEnv(gymnasium.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        instances: Sequence[Instance] | None = None,
        generator: Callable[[np.random.Generator], Instance] | None = None,
        *,
        max_robots: int = 8,
        max_tasks: int = 32,
        num_resources: int | None = None,
        sequencer: Sequencer = cheapest_insertion_order,
        noise_std: float = 0.0,
        render_mode: str | None = None,
    ):
        # sizes first, each named: numpy and gymnasium would fail later with messages of their own
        max_robots = integer(max_robots, "max_robots", low=1, high=MAX_ROBOTS)
        max_tasks = integer(max_tasks, "max_tasks", low=1, high=MAX_TASKS)
        if num_resources is not None:
            num_resources = integer(num_resources, "num_resources", low=0, high=MAX_RESOURCES)
        noise_std = number(noise_std, "noise_std", nonneg=True)
        if not callable(sequencer):
            raise InputError(
                "sequencer",
                f"expected a function (snapshot, robot, tasks) -> ordered tasks, got {type(sequencer).__name__}",
            )
        if generator is not None and not callable(generator):
            raise InputError("generator", f"expected a function rng -> Instance, got {type(generator).__name__}")
        if instances is not None and generator is not None:
            raise InputError("instances", "give either a fixed list of instances or a generator, not both")
        if instances is not None:
            instances = list(instances)
            if not instances:
                raise InputError("instances", "empty list")
            for i, inst in enumerate(instances):
                if not isinstance(inst, Instance):
                    raise InputError(f"instances[{i}]", f"expected an Instance, got {type(inst).__name__}")
        elif generator is None:
            # default: random scenarios that fill the padded maxima (K = 0 is a legal K)
            n, m, k_default = max_tasks, max_robots, 3 if num_resources is None else num_resources
            generator = lambda rng: random_scenario(rng, n=n, m=m, k=k_default)  # noqa: E731
        self.instances, self.generator = instances, generator
        self.max_robots, self.max_tasks = max_robots, max_tasks
        self.k = int(num_resources if num_resources is not None else instances[0].k if instances is not None else 3)
        for inst in instances or ():
            self._check(inst)
        self.sequencer = sequencer
        self.noise_std = noise_std
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(
                "render_mode", f"expected None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.render_mode = render_mode
        k = self.k
        self.observation_space = spaces.Dict(
            {
                "robots": spaces.Box(0.0, 1.0, (self.max_robots, 3 + k + 6), np.float32),
                "robot_mask": spaces.MultiBinary(self.max_robots),
                "tasks": spaces.Box(0.0, 1.0, (self.max_tasks, 2 + k + 4), np.float32),
                "task_mask": spaces.MultiBinary(self.max_tasks),
                "time": spaces.Box(0.0, np.finfo(np.float32).max, (1,), np.float32),
            }
        )
        self.action_space = spaces.MultiDiscrete(np.full(self.max_tasks, self.max_robots + 1))
        self.sim: Simulator | None = None
        self.snapshot: Snapshot | None = None

    def _check(self, inst: Instance) -> None:
        if inst.k != self.k:
            raise InputError("instance", f"{inst.name}: {inst.k} resources, the env has {self.k}")
        if inst.m > self.max_robots or inst.n > self.max_tasks:
            raise InputError(
                "instance",
                f"{inst.name}: {inst.m} robots / {inst.n} tasks exceed "
                f"max_robots={self.max_robots} / max_tasks={self.max_tasks}",
            )

    # ------------------------------------------------------------------ API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options and "instance" in options:
            inst = options["instance"]
        elif self.instances is not None:
            inst = self.instances[int(self.np_random.integers(len(self.instances)))]
        else:
            inst = self.generator(self.np_random)
        self._check(inst)
        self.instance = inst
        self._cap_scale = np.maximum(inst.capacity.max(0) if inst.m else np.ones(self.k), 1e-9)
        self._scale = max(float(inst.reward.max(initial=0.0)), float(inst.activation_cost.max(initial=0.0)), 1e-9)
        self.sim = Simulator(inst, seed=int(self.np_random.integers(2**31 - 1)), noise_std=self.noise_std)
        self.snapshot = self.sim.reset()
        return self._obs(), self._info()

    def step(self, action):
        if self.sim is None:
            raise InputError("step", "call reset() first")
        action = self._checked(action)
        before = self.sim.episode_return
        if self.snapshot is not None:
            self.snapshot = self.sim.step(self._allocation(action))
        reward = float(self.sim.episode_return - before)
        terminated = self.snapshot is None
        return self._obs(), reward, terminated, False, self._info()

    def render(self) -> np.ndarray | None:
        """The current state as an RGB frame (``render_mode="rgb_array"``); None otherwise."""
        if self.render_mode != "rgb_array":
            return None
        if self.sim is None:
            raise InputError("render", "call reset() first")
        from mrta_opt.dynamic.render import frame

        return frame(self.sim)

    def action_masks(self) -> np.ndarray:
        """``[max_tasks, max_robots + 1]`` bool: choice 0 always, robot slots that are allocable and fit."""
        mask = np.zeros((self.max_tasks, self.max_robots + 1), bool)
        mask[:, 0] = True
        snap = self.snapshot
        if snap is None:
            return mask
        inst = self.instance
        for r in snap.robots:
            rem = np.asarray(r.remaining)
            ok = np.zeros(self.max_tasks, bool)
            idx = [t.index for t in snap.tasks]
            ok[idx] = (inst.demand[idx] <= rem + CAPACITY_TOL).all(1)
            mask[:, r.index + 1] = ok
        return mask

    # -------------------------------------------------------------- helpers
    def _checked(self, action: Any) -> np.ndarray:
        """``action`` as an int array if it lies in :attr:`action_space`, else InputError: an
        action of another shape, a fraction or a choice beyond the robot slots is a bug in the
        agent, never to be reinterpreted (truncated, rounded or dropped) silently."""
        space = f"MultiDiscrete([{self.max_robots + 1}] * {self.max_tasks})"
        try:
            a = np.asarray(action)
        except (TypeError, ValueError) as exc:  # ragged nested lists
            raise InputError(
                "action",
                f"expected {self.max_tasks} integers (the action space is {space}), "
                f"got {type(action).__name__} ({exc})"[:300],
            ) from None
        if a.shape != (self.max_tasks,):
            raise InputError(
                "action", f"expected shape ({self.max_tasks},) (the action space is {space}), got shape {a.shape}"
            )
        if a.dtype == bool or not np.issubdtype(a.dtype, np.integer):
            raise InputError("action", f"expected integers (the action space is {space}), got dtype {a.dtype}")
        off = np.flatnonzero((a < 0) | (a > self.max_robots))
        if len(off):
            j = int(off[0])
            raise InputError(
                f"action[{j}]",
                f"{int(a[j])} is outside 0..{self.max_robots} (0 = leave task "
                f"slot {j}, i = robot slot i - 1; the action space is {space})",
            )
        return a.astype(np.int64)

    def _allocation(self, action: np.ndarray) -> dict[str, list[str]]:
        snap = self.snapshot
        robots = {r.index: r for r in snap.robots}
        tasks = {t.index: t for t in snap.tasks}
        chosen: dict[int, list] = {}
        for j, a in enumerate(action.tolist()):
            i = int(a) - 1
            if j in tasks and i in robots:
                chosen.setdefault(i, []).append(tasks[j])
        return {robots[i].id: list(self.sequencer(snap, robots[i], ts)) for i, ts in sorted(chosen.items())}

    def _obs(self) -> dict[str, np.ndarray]:
        sim, inst, k = self.sim, self.instance, self.k
        robots = np.zeros((self.max_robots, 3 + k + 6), np.float32)
        rmask = np.zeros(self.max_robots, np.int8)
        allocable = {r.index for r in self.snapshot.robots} if self.snapshot is not None else set()
        for i in range(inst.m):
            r = sim.robot_state(i)
            if r.status in (PENDING, GONE):
                continue
            robots[i, 0], robots[i, 1] = r.position[0] / inst.width, r.position[1] / inst.height
            robots[i, 2 : 2 + k] = np.asarray(r.remaining) / self._cap_scale
            robots[i, 2 + k] = inst.activation_cost[i] / self._scale
            robots[i, 3 + k :] = (
                i in allocable,
                r.status == STANDBY,
                r.deployed,
                r.status == BUSY,
                True,
                r.status == IDLE,
            )
            rmask[i] = i in allocable
        tasks = np.zeros((self.max_tasks, 2 + k + 4), np.float32)
        tmask = np.zeros(self.max_tasks, np.int8)
        n = inst.n
        status = np.asarray(sim.t_status[:n])
        seen = status != 0  # released (open, held or done)
        if n:
            tasks[:n, 0] = inst.task_pos[:, 0] / inst.width
            tasks[:n, 1] = inst.task_pos[:, 1] / inst.height
            # a demand above every robot's capacity is unservable anyway: clip it to 1
            tasks[:n, 2 : 2 + k] = np.minimum(inst.demand / self._cap_scale, 1.0)
            tasks[:n, 2 + k] = inst.reward / self._scale
            tasks[:n, 3 + k] = status == OPEN
            tasks[:n, 4 + k] = status == HELD
            tasks[:n, 5 + k] = status == DONE
            tasks[:n][~seen] = 0.0
            tmask[:n] = (status == OPEN) & (self.snapshot is not None)
        return {
            "robots": robots,
            "robot_mask": rmask,
            "tasks": tasks,
            "task_mask": tmask,
            "time": np.array([sim.time], np.float32),
        }

    def _info(self) -> dict[str, Any]:
        sim = self.sim
        return {
            "time": sim.time,
            "round": sim.rounds,
            "episode_return": sim.episode_return,
            "end_reason": sim.end_reason,
            "action_mask": self.action_masks(),
            "instance": self.instance.name,
        }


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="mrta_opt.dynamic.gym_env:DynamicAllocationEnv")
