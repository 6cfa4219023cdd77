"""Dynamic episodes (paper §4, Fig. 2): simulator, policies, rolling re-solve, records, gym env.

``import mrta_opt`` registers the Gymnasium environment ``mrta/Dynamic-v0``
(:mod:`mrta_opt.gym_register`; the env itself is :mod:`mrta_opt.dynamic.gym_env`).
"""

from mrta_opt.dynamic.policies import AuctionPolicy, NearestPolicy, Policy, RollingResolve, StaticPlanPolicy
from mrta_opt.dynamic.record import EpisodeRecord
from mrta_opt.dynamic.replay import replay
from mrta_opt.dynamic.registry import make_policy
from mrta_opt.dynamic.simulator import AllocationError, Simulator, simulate
from mrta_opt.dynamic.snapshot import Snapshot

__all__ = [
    "AllocationError",
    "AuctionPolicy",
    "EpisodeRecord",
    "NearestPolicy",
    "Policy",
    "RollingResolve",
    "Simulator",
    "Snapshot",
    "StaticPlanPolicy",
    "make_policy",
    "replay",
    "simulate",
]
