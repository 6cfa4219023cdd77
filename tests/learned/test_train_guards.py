"""`mrta train`'s guards on the run folder, for the three-layer and sac-flat trainers: a fresh
run never replaces one, ``--resume`` needs something to resume, SIGINT / SIGTERM keep the
work, ``--set`` overrides, and no progress-bar frames off a terminal."""

import csv
import os
import signal

import pytest

from mrta_opt.cli import main

FLAT = {"method": "sac-flat", "n_max": 16, "m_max": 5, "buffer_size": 40, "selection_buffer_size": None}
METHODS = {"three-layer": {}, "sac-flat": FLAT}
#: the function each trainer calls once per training step (patched to send a signal mid-run)
STEP = {
    "three-layer": ("learned.three_layer.train", "static_step"),
    "sac-flat": ("learned.sac_flat.train", "static_batch"),
}


def _rows(path):
    with open(path, newline="") as fh:
        return [{k: v for k, v in r.items() if k != "charts/wall_s"} for r in csv.DictReader(fh)]


def _one_line(capsys):
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err, err
    return err


@pytest.fixture(params=sorted(METHODS))
def method(request):
    return request.param


@pytest.fixture
def cfg(method, tmp_path, tiny_config):
    return tiny_config(tmp_path / "tiny.toml", episodes=3, eval_every=0, checkpoint_every=3, **METHODS[method])


def test_a_fresh_run_never_replaces_one(cfg, tmp_path, capsys):
    # three-layer and sac-flat silently trained over the run (its checkpoint, resume state and logs)
    out = tmp_path / "run"
    assert main(["train", "--config", str(cfg), "-o", str(out), "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    assert main(["train", "--config", str(cfg), "-o", str(out), "--quiet", "--seed", "9"]) == 2
    err = _one_line(capsys)
    assert "-o" in err and "--resume" in err and "already holds a run" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


@pytest.mark.parametrize("folder", ["missing", "empty", "checkpoint only"])
def test_resume_with_nothing_to_resume_is_refused(cfg, tmp_path, capsys, folder):
    # --resume without resume.pt started at episode 0 and overwrote checkpoint.pt
    out = tmp_path / "run"
    if folder != "missing":
        out.mkdir()
    if folder == "checkpoint only":
        (out / "checkpoint.pt").write_bytes(b"the only copy")
    assert main(["train", "--config", str(cfg), "-o", str(out), "--quiet", "--resume"]) == 2
    err = _one_line(capsys)
    assert "--resume" in err and "nothing to resume" in err
    assert (
        not out.exists()
        if folder == "missing"
        else sorted(p.name for p in out.iterdir()) == (["checkpoint.pt"] if folder == "checkpoint only" else [])
    )
    if folder == "checkpoint only":
        assert (out / "checkpoint.pt").read_bytes() == b"the only copy"


def test_a_signal_saves_a_resume_point_and_the_resumed_run_is_the_uninterrupted_one(
    method, tmp_path, tiny_config, capsys, monkeypatch
):
    # SIGTERM / Ctrl-C lost everything since the last checkpoint (every 100 episodes by default)
    import importlib

    cfg = tiny_config(
        tmp_path / "c.toml", episodes=5, eval_every=0, checkpoint_every=5, envs_per_step=1, **METHODS[method]
    )
    assert main(["train", "--config", str(cfg), "-o", str(tmp_path / "straight"), "--quiet"]) == 0
    module, name = STEP[method]
    mod = importlib.import_module(module)
    real, calls = getattr(mod, name), []

    def step_then_signal(*args):
        out = real(*args)
        calls.append(1)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGTERM)
        return out

    def not_caught(*_):
        raise AssertionError("SIGTERM reached the test: the trainer did not catch it")

    monkeypatch.setattr(mod, name, step_then_signal)
    old = signal.signal(signal.SIGTERM, not_caught)
    try:
        out = tmp_path / "cut"
        capsys.readouterr()
        assert main(["train", "--config", str(cfg), "-o", str(out), "--quiet", "--set", "threads=1"]) == 143
        err = _one_line(capsys)
        assert "interrupted (SIGTERM) at episode 2" in err and str(out / "resume.pt") in err
        assert f"resume with mrta train --config {cfg} -o {out} --resume --set threads=1" in err
        assert signal.getsignal(signal.SIGTERM) is not_caught  # the handler put back
    finally:
        signal.signal(signal.SIGTERM, old)
    monkeypatch.setattr(mod, name, real)
    assert [int(r["episode"]) for r in _rows(out / "metrics.csv")] == [0, 1]
    assert main(["train", "--config", str(cfg), "-o", str(out), "--quiet", "--resume", "--set", "threads=1"]) == 0
    assert _rows(out / "metrics.csv") == _rows(tmp_path / "straight" / "metrics.csv")


def test_set_overrides_config_fields_and_is_checked_like_the_file(cfg, tmp_path, capsys):
    import json

    out = tmp_path / "run"
    assert (
        main(
            [
                "train",
                "--config",
                str(cfg),
                "-o",
                str(out),
                "--quiet",
                "--set",
                "hidden=8",
                "--set",
                "n_tasks=[6, 8]",
                "--set",
                "critic_mode=td",
            ]
        )
        == 0
    )
    got = json.loads((out / "run.json").read_text())["config"]
    assert (got["hidden"], got["n_tasks"], got["critic_mode"]) == (8, [6, 8], "td")
    for item, field in (
        ("bogus=1", "--set.bogus"),
        ("hidden=true", "hidden"),
        ("hidden", "--set"),
        ("alpha=[1,", "--set alpha"),
        ("n_tasks=5", "n_tasks"),
    ):
        assert main(["train", "--config", str(cfg), "-o", str(tmp_path / "bad"), "--quiet", "--set", item]) == 2
        err = _one_line(capsys)
        assert f"{field}:" in err, (item, err)
    assert not (tmp_path / "bad").exists()


def test_progress_off_a_terminal_writes_no_bar_frames(cfg, tmp_path, capsys):
    # without --quiet the three-layer trainer wrote an unlabelled tqdm bar ("it") with \r frames
    # into logs; off a terminal it now prints heartbeat lines only (none in a run this short)
    assert main(["train", "--config", str(cfg), "-o", str(tmp_path / "run")]) == 0
    err = capsys.readouterr().err
    assert "\r" not in err and "it/s" not in err and "%|" not in err
