"""The verdict rules of claims.md on synthetic numbers: every changed rule gives each of its
verdicts (equivalence for "matches", per-seed means for Table 2, the by-construction rule of
Fig. 9 (a), Fig. 10's reference bar and share interval)."""

import math

import pytest

from paper import stats


def test_old_rules_say_inconclusive_not_partly():
    assert stats.compare([1, 5, 9], [2, 4, 8])[0] == stats.INCONCLUSIVE == "inconclusive"
    assert stats.similar([100, 104, 110], [100, 100, 100])[0] == stats.INCONCLUSIVE
    assert "partly" not in stats.VERDICTS


def test_equivalence_rule_for_matches_claims():
    # T2.1: "matches PSO" was tested as "beats PSO"
    pso = [260.0, 261.0, 262.0]
    assert stats.equivalent([261.0, 261.5, 260.5], pso)[0] == stats.REPRODUCED  # within ±5 %
    assert stats.equivalent([200.0, 201.0, 199.0], pso)[0] == stats.REFUTED  # far outside
    assert stats.equivalent([240.0, 275.0, 260.0], pso)[0] == stats.INCONCLUSIVE  # crosses the margin
    assert stats.equivalent([261.0], [260.0])[0] == stats.NOT_TESTABLE
    # against a single-seed (deterministic) arm: one-sample interval
    assert stats.equivalent([261.0, 261.5, 260.5], [261.0])[0] == stats.REPRODUCED
    # "beats" on the same numbers would be refuted or inconclusive: a different claim
    assert stats.compare([261.0, 261.5, 260.5], pso)[0] != stats.REPRODUCED


def _rows(seed_offsets, per_instance, seeds):
    return [(s, f"i{i}", x + seed_offsets[k]) for k, s in enumerate(seeds) for i, x in enumerate(per_instance)]


def test_table2_uses_per_seed_means():
    inst = [100.0, 150.0, 80.0, 120.0, 90.0, 160.0, 110.0, 70.0, 130.0, 140.0]
    # 3 seeds x 10 instances: the seed offsets decide; 30 values paired as independent would give a
    # much narrower interval (n = 30) than the 3 seeds support
    ours = _rows([5.0, -3.0, 1.5], inst, (0, 1, 2))
    base = _rows([0.0, 0.0, 0.0], inst, (0, 1, 2))
    v, why, iv, (ma, mb) = stats.per_seed_compare(ours, base)
    assert len(ma) == len(mb) == 3 and iv is not None and iv.n_a == 3
    assert v == stats.INCONCLUSIVE and "seed" in why
    v, *_ = stats.per_seed_compare(_rows([20.0, 22.0, 21.0], inst, (0, 1, 2)), base)
    assert v == stats.REPRODUCED
    v, *_ = stats.per_seed_compare(_rows([-20.0, -22.0, -21.0], inst, (0, 1, 2)), base)
    assert v == stats.REFUTED
    # lower is better (a cost)
    v, *_ = stats.per_seed_compare(_rows([-20.0, -22.0, -21.0], inst, (0, 1, 2)), base, higher_is_better=False)
    assert v == stats.REPRODUCED
    # a deterministic baseline (one seed) is a fixed value
    v, why, iv, _ = stats.per_seed_compare(_rows([20.0, 22.0, 21.0], inst, (0, 1, 2)), _rows([0.0], inst, (0,)))
    assert v == stats.REPRODUCED and "single-seed" in why and iv.n_a == 3
    # one seed on each side: no replicate
    assert stats.per_seed_compare(_rows([20.0], inst, (0,)), _rows([0.0], inst, (0,)))[0] == stats.NOT_TESTABLE
    # no common instances
    assert stats.per_seed_compare([(0, "a", 1.0)], [(0, "b", 1.0)])[0] == stats.NOT_TESTABLE
    # only the common instances count
    extra = ours + [(s, "only-ours", 1e6) for s in (0, 1, 2)]
    assert stats.per_seed_compare(extra, base)[2].diff == pytest.approx(iv_diff(ours, base))


def iv_diff(a, b):
    return stats.per_seed_compare(a, b)[2].diff


def test_per_seed_rule_gives_a_wider_interval_than_pairing_30_values():
    inst = [100.0 + 10 * i for i in range(10)]
    ours = _rows([5.0, -3.0, 1.5], inst, (0, 1, 2))
    base = _rows([0.0, 0.0, 0.0], inst, (0, 1, 2))
    iv = stats.per_seed_compare(ours, base)[2]
    thirty = stats.paired([x - y for (_, _, x), (_, _, y) in zip(ours, base)])
    assert (iv.hi - iv.lo) > 3 * (thirty.hi - thirty.lo)


def test_zero_shot_share_rule_and_reference_bar():
    scratch = [100.0, 104.0, 96.0]
    greedy = 120.0
    assert stats.share_verdict([90.0, 92.0, 88.0], scratch, greedy)[0] == stats.REPRODUCED  # 90 %
    assert stats.share_verdict([40.0, 42.0, 38.0], scratch, greedy)[0] == stats.REFUTED  # 40 %
    assert stats.share_verdict([40.0, 100.0, 70.0], scratch, greedy)[0] == stats.INCONCLUSIVE  # 70 % ± a lot
    # from scratch below half of greedy, or not above 0: no reference to be a share of
    v, why = stats.share_verdict([90.0, 92.0, 88.0], scratch, 250.0)
    assert v == stats.REFERENCE_NOT_TRAINED and "greedy" in why
    assert stats.share_verdict([-1.0, -2.0], [-5.0, -4.0], -20.0)[0] == stats.REFERENCE_NOT_TRAINED
    assert stats.share_verdict([90.0, 92.0], scratch, None)[0] == stats.REFERENCE_NOT_TRAINED
    assert stats.share_verdict([90.0], scratch, greedy)[0] == stats.NOT_TESTABLE
    r, lo, hi = stats.share([90.0, 92.0, 88.0], scratch)
    assert lo < r < hi and r == pytest.approx(0.9) and not math.isnan(hi)


def test_fig9a_is_not_testable_by_construction():
    from paper import ablations, budget as B, report as P

    runs = ablations.runs(B.TINY, "fig9")
    seq = ablations.fig9_variants()[0]
    arms = []
    for variant, ret, obj in (
        (seq, (50.0, 51.0, 49.0), (40.0, 41.0, 39.0)),
        ("none", (50.0, 51.0, 49.0), (30.0, 31.0, 29.0)),
    ):
        a = P.Arm(ablations.GLOBAL, runs, variant=variant)
        for seed, (r, o) in enumerate(zip(ret, obj)):
            a.curves[seed] = [{"episode": 3.0, "return": r, "objective": o, "dis_cost": 10.0, "cost_per_task": 1.0}]
            a.status[seed] = "done"
        arms.append(a)
    claims = {c.id: c for c in ablations.claims_fig9(arms, {}, B.TINY, "fig9/summary.csv")}
    assert claims["9a"].verdict == stats.BY_CONSTRUCTION and "same allocation" in claims["9a"].reason
    assert claims["9b"].verdict == stats.REPRODUCED  # the order does change the final return


def test_figure_legend_sits_below_the_axes():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from paper import report as P

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4), squeeze=False)
    for ax in axes[0]:
        for k in range(3):
            ax.plot([0, 1, 2], [k, k + 1, k + 2], label=f"a rather long arm label number {k}")
    legend = P.legend_below(fig, axes[0])
    fig.canvas.draw()
    box = legend.get_window_extent()
    assert all(box.y1 <= ax.get_window_extent().y0 for ax in axes[0])  # outside every panel
    assert len(legend.get_texts()) == 3  # one entry per arm, not one per panel
    plt.close(fig)
