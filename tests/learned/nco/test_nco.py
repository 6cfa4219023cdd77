"""nco: the torch reward is eq. 4, the numpy decoder is the torch decoder and the compiled one the numpy one, masks hold every
resource, training runs / resumes / repeats, checkpoints and params are checked."""

import time

import numpy as np
import pytest
import torch

from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate_indices, objective
from mrta_opt.generate import generate
from learned.nco import checkpoint
from learned.nco.config import NcoConfig
from learned.nco.features import DIHEDRAL, encode, supports
from learned.nco.infer import ENGINES, DecoderWeights, decode, encode_many, first_logits
from learned.nco.plugin import CHECKPOINT, NcoParams, NcoSolver, plan
from learned.nco.rollout import make_batch, rollout

SMALL = NcoConfig(dim=32, layers=2, heads=4, ff=64, validation_pyvrp_iterations=10)


def cases():
    yield generate("paper-static", n=14, m=4, seed=1)
    yield generate("uniform", n=12, m=3, k=1, seed=2).replace(return_to_start=True)
    yield generate("clustered", n=15, m=5, k=2, seed=3).replace(distance_rounding="nint", distance_cost=1.7)
    yield generate("limited-robots", n=16, m=3, seed=4)


@pytest.mark.parametrize("inst", list(cases()), ids=lambda i: i.name)
def test_torch_reward_is_the_evaluators_objective(inst):
    model = checkpoint.build(SMALL, seed=0)
    enc = encode(inst)
    out = rollout(model, make_batch([enc, enc]), 6, generator=torch.Generator().manual_seed(0))
    for b in range(2):
        for i in range(6):
            routes = out.routes(b, i, inst.m)
            ev = evaluate_indices(inst, routes)
            assert ev.feasible, ev.violations  # capacity in every resource, each task once
            assert out.value[b, i].item() * enc.value_scale == pytest.approx(ev.objective, rel=1e-4, abs=1e-3)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("inst", list(cases()), ids=lambda i: i.name)
def test_numpy_decoder_matches_torch_greedy(inst, engine):
    model = checkpoint.build(SMALL, seed=1).eval()
    with torch.no_grad():
        ref = rollout(model, make_batch([encode(inst)]), 1, greedy=True, distinct_first=False).routes(0, 0, inst.m)
    enc, pre = encode_many(model, inst, [0])
    got = decode(enc, pre, DecoderWeights.of(model), which=np.zeros(1, int), sample=np.zeros(1, bool), engine=engine)[0]
    assert got == ref


def _models():
    yield "small", checkpoint.build(SMALL, seed=1).eval()
    if CHECKPOINT.is_file():
        yield "packaged", checkpoint.load(CHECKPOINT)[1]


@pytest.mark.parametrize("inst", list(cases()) + [generate("paper-static", n=40, m=8, seed=11)], ids=lambda i: i.name)
def test_compiled_decoder_takes_the_numpy_references_decisions(inst):
    """Greedy ×8, multi-start, seeded sampling (mixed with greedy rows) and the deadline's
    chunked loop: the same routes from both engines, and step-0 logits to float64 rounding."""
    for _, model in _models():
        w = DecoderWeights.of(model)
        enc, pre = encode_many(model, inst, list(range(8)))
        fa, fb = first_logits(enc, pre, w), first_logits(enc, pre, w, engine="numpy")
        np.testing.assert_array_equal(np.isfinite(fa), np.isfinite(fb))
        np.testing.assert_allclose(fa[np.isfinite(fa)], fb[np.isfinite(fb)], rtol=0, atol=1e-12)
        order = np.argsort(-fb, axis=-1, kind="stable")[:, :4]
        runs = [
            dict(which=np.arange(8), sample=np.zeros(8, bool)),
            dict(which=np.repeat(np.arange(8), 3), sample=np.zeros(24, bool), first=order[:, 1:].reshape(-1)),
            dict(which=np.arange(12) % 8, sample=np.arange(12) % 3 > 0, seed=5),
            dict(which=np.arange(8), sample=np.zeros(8, bool), deadline=time.perf_counter() + 3600),
        ]
        for kw in runs:
            seed = kw.pop("seed", None)
            got = {
                e: decode(enc, pre, w, **kw, rng=None if seed is None else np.random.default_rng(seed), engine=e)
                for e in ENGINES
            }
            assert got["numba"] == got["numpy"]
            assert all(evaluate_indices(inst, r).feasible for r in got["numba"])


def test_compiled_decoder_breaks_exact_ties_by_the_lowest_index():
    """Interchangeable robots (same start, capacity, cost, and embeddings: torch's float32
    encoder may round identical rows apart, so they are made equal here) score every move
    alike, bit for bit, and the first of them moves (np.argmax on equal values)."""
    base = generate("uniform", n=10, m=3, seed=8)
    inst = base.replace(
        robot_pos=np.repeat(base.robot_pos[:1], 3, axis=0),
        capacity=np.repeat(base.capacity[:1], 3, axis=0),
        activation_cost=np.repeat(base.activation_cost[:1], 3),
    )
    model = checkpoint.build(SMALL, seed=1).eval()
    enc, pre = encode_many(model, inst, [0])
    pre["q_robot"][:, 1:] = pre["q_robot"][:, :1]
    pre["q_node"][:, inst.n + 1 :] = pre["q_node"][:, inst.n : inst.n + 1]
    w = DecoderWeights.of(model)
    u = first_logits(enc, pre, w).reshape(3, inst.n + 1)
    np.testing.assert_array_equal(u[0], u[1])
    np.testing.assert_array_equal(u[0], u[2])
    best = int(u.reshape(-1).argmax())
    assert best < inst.n  # the first robot's, a task
    routes = decode(enc, pre, w, which=np.zeros(1, int), sample=np.zeros(1, bool))[0]
    assert routes[0][:1] == [best]


def test_decode_refuses_an_unknown_engine():
    model = checkpoint.build(SMALL, seed=1).eval()
    inst = generate("uniform", n=5, m=2, seed=0)
    enc, pre = encode_many(model, inst, [0])
    with pytest.raises(ValueError, match="engine"):
        decode(enc, pre, DecoderWeights.of(model), which=np.zeros(1, int), sample=np.zeros(1, bool), engine="gpu")


def test_distinct_first_moves_are_distinct():
    inst = generate("uniform", n=10, m=3, seed=5)
    model = checkpoint.build(SMALL, seed=2)
    out = rollout(model, make_batch([encode(inst)]), 8, generator=torch.Generator().manual_seed(1))
    first = list(zip(out.robot[0, 0].tolist(), out.task[0, 0].tolist()))
    assert len(set(first)) == 8


def test_isometries_keep_distances_and_change_positions():
    inst = generate("uniform", n=9, m=3, seed=6)
    base = encode(inst)
    seen = set()
    for t in range(len(DIHEDRAL)):
        e = encode(inst, transform=t)
        np.testing.assert_array_equal(e.leg_tt, base.leg_tt)
        pos = e.task[:, :2]
        d = np.sqrt(((pos[:, None] - pos[None]) ** 2).sum(-1))
        np.testing.assert_allclose(
            d, np.sqrt(((base.task[:, None, :2] - base.task[None, :, :2]) ** 2).sum(-1)), atol=1e-5
        )
        seen.add(pos.round(5).tobytes())
    assert len(seen) == 8


def test_features_refuse_too_many_resources():
    inst = generate("uniform", n=5, m=2, k=5, seed=0)
    assert "K <= 4" in supports(inst)


def test_config_is_checked():
    with pytest.raises(InputError, match="dim"):
        NcoConfig(dim=10**6)
    with pytest.raises(InputError, match="families"):
        NcoConfig(families=("nope",))
    with pytest.raises(InputError, match="unknown setting"):
        NcoConfig.from_dict({"method": "nco", "hiden": 3})


def _save_tiny(tmp_path, name="c.pt", seed=0):
    path = tmp_path / name
    checkpoint.save(path, SMALL, checkpoint.build(SMALL, seed=seed), 1)
    return path


def test_checkpoint_loader_refuses_bad_files(tmp_path):
    (tmp_path / "empty.pt").write_bytes(b"")
    with pytest.raises(checkpoint.CheckpointError, match="empty"):
        checkpoint.load(tmp_path / "empty.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(checkpoint.CheckpointError, match="readable"):
        checkpoint.load(tmp_path / "junk.pt")
    good = _save_tiny(tmp_path)
    data = torch.load(good, weights_only=True)
    data["config"]["dim"] = 200000  # would allocate gigabytes: refused before building
    torch.save(data, tmp_path / "huge.pt")
    with pytest.raises(InputError, match="dim"):
        checkpoint.load(tmp_path / "huge.pt")
    data = torch.load(good, weights_only=True)
    key = next(iter(data["model"]))
    data["model"][key] = data["model"][key] * float("nan")
    torch.save(data, tmp_path / "nan.pt")
    with pytest.raises(checkpoint.CheckpointError, match="NaN"):
        checkpoint.load(tmp_path / "nan.pt")
    data = torch.load(good, weights_only=True)
    data["model"][key] = "x"
    torch.save(data, tmp_path / "type.pt")
    with pytest.raises(checkpoint.CheckpointError, match="tensor"):
        checkpoint.load(tmp_path / "type.pt")


def test_solver_modes_are_feasible_deterministic_and_best_of(tmp_path):
    ck = str(_save_tiny(tmp_path))
    inst = generate("paper-static", n=18, m=5, seed=7)
    greedy, _ = plan(inst, NcoParams(checkpoint=ck), seed=0)
    best, info = plan(inst, NcoParams(checkpoint=ck, augment=8, starts=4, samples=8), seed=0)
    again, _ = plan(inst, NcoParams(checkpoint=ck, augment=8, starts=4, samples=8), seed=0)
    assert info["rollouts"] == 8 * 4 + 8 * 8
    assert best == again
    assert evaluate_indices(inst, best).feasible
    assert objective(inst, best) >= objective(inst, greedy) - 1e-9  # the greedy rollout is among them
    res = NcoSolver().solve(inst, time_limit=30.0, seed=0, params={"checkpoint": ck})
    assert [list(r) for r in res.routes] == greedy or objective(inst, res.routes) == pytest.approx(
        objective(inst, greedy)
    )


@pytest.mark.parametrize("field,value", [("augment", 9), ("starts", 0), ("samples", 10**6), ("augment", True)])
def test_params_are_bounded(field, value):
    with pytest.raises(InputError, match=f"params.{field}"):
        NcoParams(**{field: value})


TINY = """method = "nco"
dim = 16
layers = 1
heads = 2
ff = 32
n_tasks = [6, 9]
n_robots = [2, 3]
batch_cells = 1024
max_batch = 4
rollouts = 4
steps = {steps}
eval_every = 2
checkpoint_every = 1
validation_seeds = 1
"""


def test_train_resume_and_repeat(tmp_path):
    from learned.nco.train import train

    cfg = NcoConfig.from_dict(dict(__import__("tomllib").loads(TINY.format(steps=4))))
    a = train(cfg, tmp_path / "a", progress=False, log=lambda *_: None)
    assert a["steps"] == 4
    cfg2 = cfg.__class__.from_dict({**cfg.to_dict(), "steps": 2})
    train(cfg2, tmp_path / "b", progress=False, log=lambda *_: None)
    train(cfg, tmp_path / "b", resume=True, progress=False, log=lambda *_: None)  # 2 -> 4
    sa = torch.load(tmp_path / "a" / "last.pt", weights_only=True)["model"]
    sb = torch.load(tmp_path / "b" / "last.pt", weights_only=True)["model"]
    for k in sa:
        assert torch.equal(sa[k], sb[k]), k  # resumed == uninterrupted
    rows = (tmp_path / "a" / "metrics.csv").read_text().splitlines()
    assert len(rows) == 1 + 4
    assert (tmp_path / "a" / "validation.csv").is_file() and (tmp_path / "a" / "curve.png").is_file()
    checkpoint.load(tmp_path / "a" / "checkpoint.pt")
    with pytest.raises(InputError, match="already holds a run"):
        train(cfg, tmp_path / "a", progress=False, log=lambda *_: None)


def test_train_command_refuses_a_bad_resume_file(tmp_path, capsys):
    from mrta_opt.cli import main

    cfg = tmp_path / "nco.toml"
    cfg.write_text(TINY.format(steps=2))
    run = tmp_path / "run"
    run.mkdir()
    (run / "resume.pt").write_bytes(b"garbage")
    assert main(["train", "--config", str(cfg), "--out", str(run), "--resume", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "resume" in err[0]


def test_simulator_policy_runs_an_episode_and_repeats(tmp_path):
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.simulator import simulate

    ck = str(_save_tiny(tmp_path))
    inst = generate("paper-dynamic", n=12, m=5, seed=3)
    runs = [simulate(inst, make_policy("nco", params={"checkpoint": ck}), seed=1, policy_name="nco") for _ in range(2)]
    assert runs[0].return_ == runs[1].return_ and runs[0].tasks_completed == runs[1].tasks_completed
    assert runs[0].tasks_completed > 0


def test_cli_solves_with_nco(tmp_path, capsys):
    from mrta_opt.cli import main

    ck = str(_save_tiny(tmp_path))
    inst = generate("uniform", n=10, m=3, seed=8)
    inst.dump(tmp_path / "i.json")
    assert (
        main(
            [
                "solve",
                "--solver",
                "nco",
                "--params",
                f'{{"checkpoint": "{ck}", "augment": 8}}',
                str(tmp_path / "i.json"),
                "-o",
                str(tmp_path / "s.json"),
            ]
        )
        == 0
    )
    assert main(["evaluate", str(tmp_path / "i.json"), str(tmp_path / "s.json")]) == 0
    assert main(["solve", "--solver", "nco", "--params", '{"augment": 99}', str(tmp_path / "i.json")]) == 2
    assert "params.augment" in capsys.readouterr().err


def test_resume_from_last_weights_alone_is_a_warm_restart(tmp_path):
    from learned.nco.train import train

    cfg = NcoConfig.from_dict(dict(__import__("tomllib").loads(TINY.format(steps=2))))
    train(cfg, tmp_path / "r", progress=False, log=lambda *_: None)
    (tmp_path / "r" / "resume.pt").unlink()
    before = torch.load(tmp_path / "r" / "last.pt", weights_only=True)["model"]
    cfg4 = NcoConfig.from_dict({**cfg.to_dict(), "steps": 4})
    res = train(cfg4, tmp_path / "r", resume=True, progress=False, log=lambda *_: None)
    assert (res["started_at"], res["steps"]) == (2, 4)
    rows = (tmp_path / "r" / "metrics.csv").read_text().splitlines()
    assert [int(r.split(",")[0]) for r in rows[1:]] == [1, 2, 3, 4]
    after = torch.load(tmp_path / "r" / "last.pt", weights_only=True)["model"]
    assert any(not torch.equal(before[k], after[k]) for k in before)


def _tiny(steps, **changes):
    data = dict(__import__("tomllib").loads(TINY.format(steps=steps)))
    return NcoConfig.from_dict({**data, **changes})


def _quiet(*_):
    return None


def test_a_cut_off_last_log_row_is_dropped_on_resume(tmp_path):
    # a run killed mid-append left "1" (the start of a row) as metrics.csv's last line: the
    # resume kept it (its step 1 <= 2) and the curve's float(None) made every --resume a TypeError
    from learned.nco.train import METRICS, train

    run = tmp_path / "r"
    train(_tiny(2), run, progress=False, log=_quiet)
    with (run / "metrics.csv").open("a") as fh:
        fh.write("1")
    with (run / "validation.csv").open("a") as fh:
        fh.write("2,8,4.")
    train(_tiny(4), run, resume=True, progress=False, log=_quiet)
    lines = (run / "metrics.csv").read_text().splitlines()
    assert [int(ln.split(",")[0]) for ln in lines[1:]] == [1, 2, 3, 4]
    assert all(len(ln.split(",")) == len(METRICS) for ln in lines)
    assert [int(ln.split(",")[0]) for ln in (run / "validation.csv").read_text().splitlines()[1:]] == [2, 4]


def test_a_fresh_run_over_old_logs_is_refused(tmp_path):
    # without resume.pt (deleted, or a run that never reached its first checkpoint) a fresh run
    # appended its rows to the old metrics.csv
    from learned.nco.train import train

    run = tmp_path / "r"
    train(_tiny(2), run, progress=False, log=_quiet)
    for name in ("resume.pt", "last.pt", "checkpoint.pt"):
        (run / name).unlink()
    before = (run / "metrics.csv").read_bytes()
    with pytest.raises(InputError, match="already holds a run.*--resume") as exc:
        train(_tiny(2), run, progress=False, log=_quiet)
    assert exc.value.field == "-o" and (run / "metrics.csv").read_bytes() == before


def test_a_warm_restart_with_another_network_size_is_one_line(tmp_path):
    # checkpoint.load(last.pt) built last.pt's network, then load_state_dict into the config's:
    # a RuntimeError traceback (size mismatch) instead of one line
    from learned.nco.train import train

    run = tmp_path / "r"
    train(_tiny(2), run, progress=False, log=_quiet)
    (run / "resume.pt").unlink()
    with pytest.raises(InputError) as exc:
        train(_tiny(4, dim=32, ff=64), run, resume=True, progress=False, log=_quiet)
    assert exc.value.field.endswith("last.pt:config.dim")


def test_the_cli_never_rewrites_its_input_config_and_names_what_it_wrote(tmp_path, capsys):
    # --config DIR/config.toml -o DIR replaced the user's file (comments and all) with the
    # run's copy; --episodes 0 said "-> DIR/checkpoint.pt", a file it never wrote
    from mrta_opt.cli import main

    run = tmp_path / "r"
    run.mkdir()
    text = "# my settings\n" + TINY.format(steps=2)
    (run / "config.toml").write_text(text)
    assert main(["train", "--config", str(run / "config.toml"), "-o", str(run), "--quiet", "--episodes", "0"]) == 0
    out = capsys.readouterr().out
    assert (run / "config.toml").read_text() == text
    assert not (run / "checkpoint.pt").exists() and "checkpoint.pt" not in out.replace("no checkpoint.pt", "")
    assert f"{run / 'last.pt'}" in out and (run / "last.pt").is_file()


def test_resume_with_nothing_to_resume_is_one_line(tmp_path, capsys):
    from mrta_opt.cli import main

    cfg = tmp_path / "nco.toml"
    cfg.write_text(TINY.format(steps=2))
    for run in (tmp_path / "missing", tmp_path / "empty"):
        if run.name == "empty":
            run.mkdir()
        assert main(["train", "--config", str(cfg), "-o", str(run), "--resume", "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "--resume" in err and "nothing to resume" in err


def test_a_signal_stops_at_the_step_with_its_resume_state(tmp_path, capsys, monkeypatch):
    import os
    import signal

    from mrta_opt.cli import main
    from learned.nco import train as nco_train

    cfg = tmp_path / "nco.toml"
    cfg.write_text(TINY.format(steps=4).replace("checkpoint_every = 1", "checkpoint_every = 4"))
    assert main(["train", "--config", str(cfg), "-o", str(tmp_path / "straight"), "--quiet"]) == 0
    real, calls = nco_train.draw, []

    def draw_then_signal(*args):
        calls.append(1)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGINT)
        return real(*args)

    def not_caught(*_):
        raise AssertionError("SIGINT reached the test: the trainer did not catch it")

    monkeypatch.setattr(nco_train, "draw", draw_then_signal)
    old = signal.signal(signal.SIGINT, not_caught)
    try:
        capsys.readouterr()
        assert main(["train", "--config", str(cfg), "-o", str(tmp_path / "cut"), "--quiet"]) == 130
    finally:
        signal.signal(signal.SIGINT, old)
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "interrupted (SIGINT) at step 2" in err and "--resume" in err
    monkeypatch.setattr(nco_train, "draw", real)
    assert main(["train", "--config", str(cfg), "-o", str(tmp_path / "cut"), "--quiet", "--resume"]) == 0
    sa = torch.load(tmp_path / "straight" / "last.pt", weights_only=True)["model"]
    sb = torch.load(tmp_path / "cut" / "last.pt", weights_only=True)["model"]
    assert all(torch.equal(sa[k], sb[k]) for k in sa)  # resumed == uninterrupted
