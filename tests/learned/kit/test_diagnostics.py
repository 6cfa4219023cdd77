"""Training diagnostics (issue 21): Global entropy / log M, top-π and the Global critic's R²
in metrics.csv and the `mrta train` summary of three-layer and sac-flat runs."""

import math

import pytest

torch = pytest.importorskip("torch")

from learned.kit.diagnostics import COLUMNS, ENTROPY, R2, TOP, explained_variance, policy_stats, summary  # noqa: E402
from learned.kit.runfolder import read_rows  # noqa: E402
from mrta_opt.cli import main  # noqa: E402


def test_a_uniform_policy_has_entropy_ratio_one_and_top_pi_one_over_m():
    valid = torch.zeros(2, 3, 5, dtype=torch.bool)
    valid[0, 0, :4] = True  # M = 4
    valid[0, 1, :2] = True  # M = 2
    valid[0, 2, :1] = True  # one choice: not a decision
    valid[1, :, :5] = True  # M = 5 on every task
    probs = valid.double() / valid.sum(-1, keepdim=True).clamp(min=1)
    ratio, top, count = policy_stats(probs, valid)
    assert count.tolist() == [2, 3]
    assert (ratio / count).tolist() == pytest.approx([1.0, 1.0])
    assert top.tolist() == pytest.approx([1 / 4 + 1 / 2, 3 / 5])
    real = torch.tensor([[True, False, True], [True, True, False]])  # padded tasks do not count
    _, _, count = policy_stats(probs, valid, real)
    assert count.tolist() == [1, 2]


def test_a_deterministic_policy_has_entropy_zero_and_top_pi_one():
    valid = torch.ones(1, 2, 3, dtype=torch.bool)
    probs = torch.tensor([[[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]])
    ratio, top, count = policy_stats(probs, valid)
    assert float(ratio[0]) == pytest.approx(0.0, abs=1e-9) and float(top[0] / count[0]) == 1.0


def test_the_three_layer_acting_reports_ratio_one_for_a_uniform_actor():
    from learned.three_layer import checkpoint
    from learned.three_layer.config import TrainConfig
    from learned.three_layer.episodes import static_decision
    from learned.three_layer.train import act
    from mrta_opt.generate import generate

    cfg = TrainConfig(hidden=16)
    nets = checkpoint.build_networks(cfg, seed=0)

    class Uniform(torch.nn.Module):  # equal logits over the allocable robots
        def forward(self, robots, tasks, robot_mask, task_mask):
            return torch.zeros(*tasks.shape[:2], robots.shape[1]).masked_fill(~robot_mask[:, None, :], -1e9)

    nets["actor"] = Uniform()
    ds = [static_decision(generate("paper-static", n=n, m=m, seed=s), cfg) for s, (n, m) in enumerate([(9, 4), (6, 3)])]
    _, acted = act(nets, ds, cfg, torch.Generator().manual_seed(0))
    ratio, top, count = acted.policy
    assert count.tolist() == [9, 6]
    assert (ratio / count).tolist() == pytest.approx([1.0, 1.0], abs=1e-6)
    assert (top / count).tolist() == pytest.approx([1 / 4, 1 / 3], abs=1e-6)


def test_explained_variance():
    t = torch.tensor([1.0, 2.0, 4.0, 7.0])
    assert explained_variance(t, t) == pytest.approx(1.0)
    assert explained_variance(t, torch.full_like(t, float(t.mean()))) == pytest.approx(0.0)
    assert explained_variance(t, t + 3.0) == pytest.approx(1.0)  # an offset is not variance (R² of the fit)
    assert explained_variance(torch.ones(4), t) is None  # targets that do not vary: undefined
    assert explained_variance(t, -t) < 0


def test_summary_means_the_last_rows():
    rows = [{ENTROPY: "0.9", TOP: "0.2", R2: ""}, {ENTROPY: "0.7", TOP: "0.4", R2: "0.5"}]
    assert summary(rows) == ", global entropy/log M 0.80, top-π 0.30, critic R² 0.50 (last 2 episodes)"
    assert summary([{ENTROPY: ""}]) == ""


@pytest.mark.parametrize(
    "fields",
    [
        {},
        {"env": "dynamic", "family": "paper-dynamic", "critic_mode": "td"},
        {"method": "sac-flat", "n_max": 12, "m_max": 5},
    ],
    ids=["three-layer", "three-layer-dynamic", "sac-flat"],
)
def test_training_logs_the_diagnostics(tmp_path, tiny_config, capsys, fields):
    cfg = tiny_config(tmp_path / "tiny.toml", **{"episodes": 8, "envs_per_step": 2, **fields})
    assert main(["train", "--config", str(cfg), "-o", str(tmp_path / "run"), "--quiet"]) == 0
    line = capsys.readouterr().out
    assert "global entropy/log M" in line and "top-π" in line and "critic R²" in line
    rows = read_rows(tmp_path / "run" / "metrics.csv", "episode")
    assert len(rows) == 8 and set(COLUMNS) <= set(rows[0])
    for key in (ENTROPY, TOP):  # every episode took Global decisions
        vals = [float(r[key]) for r in rows]
        assert all(0.0 <= v <= 1.0 + 1e-6 for v in vals), (key, vals)
    r2 = [float(r[R2]) for r in rows if r[R2]]  # once the buffer holds a batch (batch_size 4)
    assert r2 and all(math.isfinite(v) and v <= 1.0 + 1e-9 for v in r2)
    assert (tmp_path / "run" / "curve.png").stat().st_size > 0
