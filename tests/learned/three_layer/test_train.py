"""`mrta train` end to end on a tiny budget: outputs, resume, determinism, errors."""

import csv

import pytest
import torch

from mrta_opt.cli import main
from mrta_opt.errors import InputError
from learned.three_layer import checkpoint

TINY = """
episodes = {episodes}
n_tasks = [8, 10]
n_robots = [3, 4]
batch_size = 4
buffer_size = 20
selection_buffer_size = 200
updates_per_episode = 2
hidden = 16
eval_every = {eval_every}
eval_instances = 1
checkpoint_every = 3
allow_stop = false
{extra}
"""


def write_cfg(path, episodes=4, extra="", eval_every=3):
    path.write_text(TINY.format(episodes=episodes, extra=extra, eval_every=eval_every))
    return path


def rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_tiny_run_writes_outputs_and_resumes(tmp_path, capsys):
    cfg = write_cfg(tmp_path / "tiny.toml", episodes=4)
    out = tmp_path / "run"
    assert main(["train", "--config", str(cfg), "--out", str(out), "--quiet"]) == 0
    for name in ("checkpoint.pt", "resume.pt", "metrics.csv", "eval.csv", "curve.png", "run.json"):
        assert (out / name).is_file(), name
    assert (out / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    first = rows(out / "metrics.csv")
    assert [int(r["episode"]) for r in first] == [0, 1, 2, 3]
    assert first[-1]["losses/global_critic"] != ""  # updates ran once the buffer held a batch
    _, _, ep = checkpoint.load(out / "checkpoint.pt")
    assert ep == 4
    assert "trained 4 episodes" in capsys.readouterr().out
    # resume continues from episode 4 and keeps the earlier rows
    assert main(["train", "--config", str(cfg), "--out", str(out), "--resume", "--episodes", "6", "--quiet"]) == 0
    again = rows(out / "metrics.csv")
    assert [int(r["episode"]) for r in again] == list(range(6))
    assert again[:4] == first
    assert checkpoint.load(out / "checkpoint.pt")[2] == 6
    assert "(4 -> 6)" in capsys.readouterr().out


def test_resume_with_a_different_config_fails(tmp_path):
    out = tmp_path / "run"
    assert main(["train", "--config", str(write_cfg(tmp_path / "a.toml", 3)), "--out", str(out), "--quiet"]) == 0
    other = write_cfg(tmp_path / "b.toml", 3, extra="alpha = 0.2")
    with pytest.raises(InputError, match="different config"):
        from learned.three_layer.config import TrainConfig
        from learned.three_layer.train import train

        train(TrainConfig.from_toml(other), out, resume=True, progress=False)


def test_resume_state_from_before_the_new_fields_reads_them_as_it_was_trained(tmp_path):
    # a resume.pt written before dynamic_scale / global_decode existed was read with the new
    # defaults, so resuming it with its own TOML silently switched the run's Env B normalisers
    # (round -> episode) mid-run; it is read as what its training did: round normalisers, k ~ pi
    # acting (the "argmax" decode's training), one episode per step
    import json

    from learned.three_layer.config import TrainConfig
    from learned.three_layer.train import train

    out = tmp_path / "run"
    assert main(["train", "--config", str(write_cfg(tmp_path / "a.toml", 3)), "--out", str(out), "--quiet"]) == 0
    state = torch.load(out / "resume.pt", weights_only=True)
    old = json.loads(state["config"])
    for key in checkpoint.LEGACY:
        old.pop(key)
    state["config"] = json.dumps(old)
    torch.save(state, out / "resume.pt")
    with pytest.raises(InputError, match="different config.*dynamic_scale = 'round'"):
        train(TrainConfig.from_toml(write_cfg(tmp_path / "b.toml", 4)), out, resume=True, progress=False)
    with pytest.raises(InputError, match="different config.*global_decode = 'argmax'"):
        train(
            TrainConfig.from_toml(
                write_cfg(tmp_path / "b.toml", 4, extra='global_decode = "pack"\ndynamic_scale = "round"')
            ),
            out,
            resume=True,
            progress=False,
        )
    same = write_cfg(tmp_path / "c.toml", 4, extra='dynamic_scale = "round"')
    assert train(TrainConfig.from_toml(same), out, resume=True, progress=False)["started_at"] == 3


def test_resuming_a_finished_run_says_so(tmp_path, capsys):
    # --resume on a run already at (or past) its episodes: the held-out objective read back
    # from eval.csv is a string, and the summary line was a ValueError traceback
    cfg = write_cfg(tmp_path / "tiny.toml", episodes=3)
    out = tmp_path / "run"
    assert main(["train", "--config", str(cfg), "--out", str(out), "--quiet"]) == 0
    before = (out / "checkpoint.pt").read_bytes()
    capsys.readouterr()
    for episodes in ("3", "2"):
        assert (
            main(["train", "--config", str(cfg), "--out", str(out), "--resume", "--quiet", "--episodes", episodes]) == 0
        )
        line = capsys.readouterr().out
        assert "trained 0 episodes (3 -> 3)" in line and "held-out greedy objective" in line
    assert (out / "checkpoint.pt").read_bytes() == before


def test_same_seed_same_training(tmp_path):
    cfg = write_cfg(tmp_path / "tiny.toml", episodes=3, eval_every=0)
    for name in ("a", "b"):
        assert main(["train", "--config", str(cfg), "--out", str(tmp_path / name), "--quiet"]) == 0
    _, na, _ = checkpoint.load(tmp_path / "a" / "checkpoint.pt")
    _, nb, _ = checkpoint.load(tmp_path / "b" / "checkpoint.pt")
    for name in ("actor", "selector", "critic"):
        sa, sb = na[name].state_dict(), nb[name].state_dict()
        assert all(torch.equal(sa[k], sb[k]) for k in sa)
    ra, rb = rows(tmp_path / "a" / "metrics.csv"), rows(tmp_path / "b" / "metrics.csv")
    strip = lambda rs: [{k: v for k, v in r.items() if k != "charts/wall_s"} for r in rs]  # noqa: E731
    assert strip(ra) == strip(rb)


def test_bad_config_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("episodes = 3\nbogus = 1\n")
    assert main(["train", "--config", str(bad), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "bogus" in err


def test_out_that_is_a_file_and_config_that_is_a_directory_are_one_line(tmp_path, capsys):
    # -o naming a file (or a path under one) and --config naming a directory were
    # FileExistsError / NotADirectoryError / IsADirectoryError tracebacks
    cfg = write_cfg(tmp_path / "tiny.toml", episodes=1, eval_every=0)
    (tmp_path / "afile").write_text("keep")
    for out in (tmp_path / "afile", tmp_path / "afile" / "sub"):
        assert main(["train", "--config", str(cfg), "--out", str(out), "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "--out" in err and "not a directory" in err
    assert (tmp_path / "afile").read_text() == "keep"
    assert main(["train", "--config", str(tmp_path), "--out", str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(tmp_path) in err and not (tmp_path / "r").exists()


def test_missing_torch_is_one_line(tmp_path, monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "torch" else real(name, *a))
    assert main(["train", "--config", "x.toml", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert "needs torch" in err and err.count("\n") == 0
