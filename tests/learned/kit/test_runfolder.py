"""learned.kit.runfolder: CSV logs read back without a cut-off row; the folder checks; the stop
request."""

import os
import signal

import pytest

from mrta_opt.errors import InputError
from learned.kit import runfolder

FIELDS = ("step", "value", "note")


def test_a_cut_off_or_malformed_row_is_not_read(tmp_path):
    # a run killed mid-write (or an older trainer's appended log) left a partial last row
    path = tmp_path / "m.csv"
    runfolder.write_csv(
        path, FIELDS, [{"step": s, "value": s / 10, "note": "a, b" if s == 1 else ""} for s in (1, 2, 3)]
    )
    with path.open("a", newline="") as fh:
        fh.write("x,y,z\r\n4,0.4")  # a malformed row, then one cut off mid-write
    assert [r["step"] for r in runfolder.read_rows(path, "step")] == ["1", "2", "3"]
    assert [r["step"] for r in runfolder.read_rows(path, "step", below=3)] == ["1", "2"]
    assert runfolder.read_rows(path, "step")[0]["note"] == "a, b"
    assert runfolder.read_rows(tmp_path / "absent.csv", "step") == []


def test_folder_checks_name_the_options(tmp_path):
    runfolder.check_fresh(tmp_path / "new")
    (tmp_path / "config.toml").write_text("")
    runfolder.check_fresh(tmp_path)  # a folder holding only the user's files is no run
    (tmp_path / "metrics.csv").write_text("episode\n")
    with pytest.raises(InputError, match="already holds a run .metrics.csv.; pass --resume") as exc:
        runfolder.check_fresh(tmp_path)
    assert exc.value.field == "-o"
    with pytest.raises(InputError, match=r"nothing to resume: no .*resume.pt \(nor last.pt\)"):
        runfolder.check_resumable(tmp_path, alternatives=("last.pt",))
    (tmp_path / "last.pt").write_bytes(b"")
    runfolder.check_resumable(tmp_path, alternatives=("last.pt",))
    with pytest.raises(InputError, match="does not exist"):
        runfolder.check_resumable(tmp_path / "new")


def test_the_input_config_is_recognised_through_other_paths(tmp_path):
    cfg = tmp_path / "run" / "config.toml"
    cfg.parent.mkdir()
    cfg.write_text("x = 1\n")
    assert runfolder.keep_input(cfg, tmp_path / "run" / ".." / "run" / "config.toml")
    assert not runfolder.keep_input(cfg, tmp_path / "other.toml")
    assert not runfolder.keep_input(cfg, None)


def test_stop_request_catches_a_signal_once_and_restores_the_handlers():
    def outer(*_):
        raise AssertionError("reached the outer handler")

    old = signal.signal(signal.SIGTERM, outer)
    try:
        with runfolder.StopRequest() as stop:
            assert not stop
            os.kill(os.getpid(), signal.SIGTERM)
            assert stop and stop.name == "SIGTERM" and stop.exit_status == 143
            assert signal.getsignal(signal.SIGTERM) is outer  # a second signal is not held back
        assert signal.getsignal(signal.SIGTERM) is outer
        with runfolder.StopRequest(enabled=False) as off:
            assert signal.getsignal(signal.SIGTERM) is outer and not off
    finally:
        signal.signal(signal.SIGTERM, old)
    line = runfolder.interrupted_line(stop, "episode", 7, runfolder.Path("runs/x"))
    assert line == "interrupted (SIGTERM) at episode 7, state saved in runs/x/resume.pt"
