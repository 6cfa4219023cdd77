import pytest

from mrta_opt.bench.spread import seed_spread, t975, t_interval


def test_t_interval_matches_the_textbook():
    mean, half = t_interval([1.0, 2.0, 3.0])  # sd 1, t(0.975, 2) = 4.303
    assert mean == pytest.approx(2.0) and half == pytest.approx(4.303 / 3**0.5, rel=1e-4)
    assert t_interval([5.0]) is None
    assert t975(1) == pytest.approx(12.706, rel=1e-4) and t975(1000) == pytest.approx(1.962, rel=1e-3)


def test_seed_spread_averages_per_seed_over_common_instances():
    rows = [
        {"solver": "a", "seed": s, "instance_sha256": i, "gap": g}
        for s, i, g in ((0, "x", 0.1), (0, "y", 0.3), (1, "x", 0.2), (1, "y", 0.4), (2, "x", 0.9))
    ]
    rows += [{"solver": "b", "seed": 0, "instance_sha256": "x", "gap": 0.5}]  # one seed: no spread
    out = seed_spread(rows, key=lambda r: r["solver"])
    assert set(out) == {"a"}
    mean, half, k = out["a"]
    # only x is common to seeds 0, 1 and 2: per-seed means 0.1, 0.2, 0.9
    assert k == 3 and mean == pytest.approx(0.4)
    assert half == pytest.approx(t_interval([0.1, 0.2, 0.9])[1])


def test_t_quantile_is_exact_beyond_the_old_table():
    # the hard-coded table jumped to 2.021 for df 31-40 and 2.000 for 41-60 (scipy: 2.0301, 2.0141)
    assert t975(35) == pytest.approx(2.0301, abs=1e-4)
    assert t975(45) == pytest.approx(2.0141, abs=1e-4)
    assert t975(7) == pytest.approx(2.3646, abs=1e-4)
