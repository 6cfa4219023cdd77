"""Hand-checkable instances from ``tests/data`` shared by the solver tests."""

from __future__ import annotations

from pathlib import Path

from mrta_opt.instance import Instance

DATA = Path(__file__).resolve().parents[1] / "data"


def cluster_instance() -> Instance:
    """Robot A0 at the origin with two tasks next to it; idle robot A1 (activation 6) next to a
    cluster of three tasks worth 3 each. One or two tasks cost A1 more than they earn and the
    cluster is too far for A0, but the three together pay for A1 (9 - 6 - 1.5 > 0)."""
    return Instance.load(DATA / "cluster.json")
