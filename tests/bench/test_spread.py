import pytest

from mrta_opt.bench.spread import seed_spread, t975, t_interval


def test_t_interval_matches_the_textbook():
    mean, half = t_interval([1.0, 2.0, 3.0])  # sd 1, t(0.975, 2) = 4.303
    assert mean == pytest.approx(2.0) and half == pytest.approx(4.303 / 3 ** 0.5)
    assert t_interval([5.0]) is None
    assert t975(1) == pytest.approx(12.706) and t975(1000) == pytest.approx(1.96)


def test_seed_spread_averages_per_seed_over_common_instances():
    rows = [{"solver": "a", "seed": s, "instance_sha256": i, "gap": g}
            for s, i, g in ((0, "x", 0.1), (0, "y", 0.3), (1, "x", 0.2), (1, "y", 0.4), (2, "x", 0.9))]
    rows += [{"solver": "b", "seed": 0, "instance_sha256": "x", "gap": 0.5}]  # one seed: no spread
    out = seed_spread(rows, key=lambda r: r["solver"])
    assert set(out) == {"a"}
    mean, half, k = out["a"]
    # only x is common to seeds 0, 1 and 2: per-seed means 0.1, 0.2, 0.9
    assert k == 3 and mean == pytest.approx(0.4)
    assert half == pytest.approx(t_interval([0.1, 0.2, 0.9])[1])
