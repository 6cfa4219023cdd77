"""Time limits must be finite and capped wherever they enter (issue 15 item 9): an infinite
one made pyvrp run forever, OR-Tools raise OverflowError and bench/simulate hang."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cli_checks import expect_bad_input
from mrta_opt.errors import InputError
from mrta_opt.fields import MAX_TIME_LIMIT, time_limit
from mrta_opt.solvers.run import solve
from tests.conftest import random_instance

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "instances" / "tiny"
SCENARIO = ROOT / "instances" / "paper-dynamic" / "paper-dynamic-n50-m15-k3-s0.json"
BAD = ["inf", "1e308", "nan", "-1", "0", str(MAX_TIME_LIMIT + 1)]


@pytest.mark.parametrize("value", BAD)
@pytest.mark.parametrize("command", ["solve", "bench", "simulate", "demo"])
def test_cli_refuses_unbounded_time_limits(capsys, tmp_path, command, value):
    args = {
        "solve": ["solve", TINY / "uniform-n6-m2-k3-s0.json", "--solver", "greedy", "-o", tmp_path / "s.json"],
        "bench": ["bench", "--instances", TINY, "--solvers", "greedy", "--db", tmp_path / "r.sqlite"],
        "simulate": ["simulate", SCENARIO, "--policy", "rolling:greedy", "-o", tmp_path / "e.json"],
        "demo": ["demo", "-o", tmp_path / "demo"],
    }[command]
    expect_bad_input(capsys, *args, "--time-limit", value, words=("--time-limit",))
    assert list(tmp_path.iterdir()) == []  # nothing written, nothing run


@pytest.mark.parametrize("value", [math.inf, 1e308, math.nan, -1.0, 0, MAX_TIME_LIMIT * 2, True, "5"])
def test_solve_refuses_unbounded_time_limits(value):
    with pytest.raises(InputError, match="time_limit"):
        solve("greedy", random_instance(4, 2), time_limit=value)


def test_time_limit_accepts_finite_numbers_up_to_the_cap():
    assert time_limit(MAX_TIME_LIMIT) == MAX_TIME_LIMIT
    assert time_limit(np.float32(0.5)) == 0.5 and time_limit(np.int64(3)) == 3.0
    with pytest.raises(InputError, match="--time-limit"):
        time_limit(10**400, "--time-limit")
