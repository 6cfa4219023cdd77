"""The lockstep stepper (learned/kit/lockstep.py): live set, per-round act on the live episodes,
held transitions completed by the next round or handed over as terminal when the episode ends,
each episode's metrics at the end."""

from __future__ import annotations

from learned.kit.lockstep import Lockstep, Round


class Countdown:
    """A stand-in simulator: ``rounds`` rounds (snapshots 0, 1, ...), then None."""

    def __init__(self, rounds: int):
        self.rounds, self.t, self.seen = rounds, 0, []

    def reset(self):
        self.t = 0
        return 0 if self.rounds else None

    def step(self, allocation):
        self.seen.append(allocation)
        self.t += 1
        return self.t if self.t < self.rounds else None

    def metrics(self):
        return {"rounds": len(self.seen)}


def test_rounds_pending_and_terminal():
    sims = [Countdown(3), Countdown(0), Countdown(1), Countdown(2)]
    step = Lockstep(sims)
    assert step.first == [0, None, 0, 0]
    calls, completed, ended = [], [], []

    def act(live, snaps):
        calls.append((live, snaps))
        return Round(
            [f"a{b}.{t}" for b, t in zip(live, snaps)],
            [(b, t) for b, t in zip(live, snaps)],
            next_state=[f"s{b}.{t}" for b, t in zip(live, snaps)],
        )

    def complete(items, nxt, rows):
        completed.append([(item, nxt[x]) for item, x in zip(items, rows)])

    metrics = step.run(act, complete, lambda episodes, items: ended.append((episodes, items)))
    assert calls == [([0, 2, 3], [0, 0, 0]), ([0, 3], [1, 1]), ([0], [2])]
    assert completed == [[((0, 0), "s0.1"), ((3, 0), "s3.1")], [((0, 1), "s0.2")]]
    assert ended == [([2], [(2, 0)]), ([3], [(3, 1)]), ([0], [(0, 2)])]
    assert [m["rounds"] for m in metrics] == [3, 0, 1, 2]
    assert sims[0].seen == ["a0.0", "a0.1", "a0.2"] and sims[3].seen == ["a3.0", "a3.1"]


def test_nothing_held_calls_neither():
    step = Lockstep([Countdown(2), Countdown(1)])

    def never(*_):
        raise AssertionError("nothing was held")

    assert step.run(lambda live, snaps: Round([{}] * len(live)), never, never) == [{"rounds": 2}, {"rounds": 1}]
