"""E simulators stepped in lockstep: the dynamic episodes of one training step, side by side
(three-layer and sac-flat on Env B).

:class:`Lockstep` resets every simulator (``first``: the snapshots it started from, None for an
episode with no round), then runs rounds while any episode is live: one call of the method's
``act`` on the live episodes' snapshots, which returns a :class:`Round` (each live episode's
allocation and its transition, and the state that completes the previous round's transitions
of those episodes); every simulator then steps with its allocation. A transition is held
until its episode's next round (``complete`` receives it with that round's state) or its end
(``terminal`` receives it): what a TD critic stores. At the end, each episode's
``Simulator.metrics()``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Sequence

if TYPE_CHECKING:
    from mrta_opt.dynamic.simulator import Simulator
    from mrta_opt.dynamic.snapshot import Allocation, Snapshot


@dataclass(frozen=True)
class Round:
    """What ``act`` returns for the live episodes, in the order it was given them:
    ``allocations`` (one each, what its simulator steps with), ``pending`` (one each, the
    transition to complete once its next state or its end is known; None, or a None entry:
    nothing to hold) and ``next_state`` (what completes the previous round's transitions of
    these episodes: handed to ``complete`` with their positions in this round)."""

    allocations: Sequence[Allocation]
    pending: Sequence[Any] | None = None
    next_state: Any = None


#: ``act(live, snapshots) -> Round``: ``live`` the episode indices still running, ``snapshots``
#: their current snapshots (same order)
Act = Callable[[list[int], list["Snapshot"]], Round]
#: ``complete(items, next_state, rows)``: held transitions ``items`` of the episodes at
#: positions ``rows`` of this round, whose ``Round.next_state`` is ``next_state``
Complete = Callable[[list[Any], Any, list[int]], None]
#: ``terminal(episodes, items)``: the held transitions of the episodes that ended this round
Terminal = Callable[[list[int], list[Any]], None]


class Lockstep:
    """``sims`` reset at once; :meth:`run` plays them to the end (see the module)."""

    def __init__(self, sims: Sequence[Simulator]):
        self.sims = list(sims)
        #: each episode's first snapshot (None: the episode has no round)
        self.first: list[Snapshot | None] = [sim.reset() for sim in self.sims]

    def run(self, act: Act, complete: Complete | None = None, terminal: Terminal | None = None) -> list[dict[str, Any]]:
        """Every round of every live episode, one ``act`` call a round; returns the episodes'
        ``Simulator.metrics()``. Per round: ``act``; the held transitions of the episodes that
        have this round, to ``complete`` (one call, in round order); the new ones held; every
        live simulator steps; the held transitions of the episodes that just ended, to
        ``terminal`` (one call, in round order). Neither is called with nothing to hand over."""
        snaps = list(self.first)
        pending: dict[int, Any] = {}
        while any(s is not None for s in snaps):
            live = [b for b, s in enumerate(snaps) if s is not None]
            rnd = act(live, [s for s in snaps if s is not None])
            waiting = [x for x, b in enumerate(live) if b in pending]
            if waiting:
                items = [pending.pop(live[x]) for x in waiting]
                if complete is not None:
                    complete(items, rnd.next_state, waiting)
            for b, item in zip(live, rnd.pending or ()):
                if item is not None:
                    pending[b] = item
            ended: list[int] = []
            for x, b in enumerate(live):
                snaps[b] = self.sims[b].step(rnd.allocations[x])
                if snaps[b] is None and b in pending:
                    ended.append(b)
            if ended:
                done = [pending.pop(b) for b in ended]
                if terminal is not None:
                    terminal(ended, done)
        return [sim.metrics() for sim in self.sims]
