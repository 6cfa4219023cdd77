"""learned.kit.runfolder: CSV rows written whole and read back without a cut-off row; the folder
checks; the stop request."""

import errno
import os
import signal

import pytest

from mrta_opt.errors import InputError
from learned.kit import runfolder

FIELDS = ("step", "value", "note")


def test_rows_are_appended_whole_and_a_failed_write_is_cut_back(tmp_path, monkeypatch):
    # disk full part-way through a row left a partial line that the next row was merged into
    path = tmp_path / "m.csv"
    runfolder.append_row(path, FIELDS, {"step": 1, "value": 0.5, "note": "a, b"})
    runfolder.append_row(path, FIELDS, {"step": 2, "value": 0.25})
    before = path.read_bytes()
    real = os.write

    def half_then_full(fd, data):
        real(fd, bytes(data[: len(data) // 2]))
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "write", half_then_full)
    with pytest.raises(OSError):
        runfolder.append_row(path, FIELDS, {"step": 3, "value": 0.125})
    monkeypatch.setattr(os, "write", real)
    assert path.read_bytes() == before
    runfolder.append_row(path, FIELDS, {"step": 3, "value": 0.125})
    assert [r["step"] for r in runfolder.read_rows(path, "step")] == ["1", "2", "3"]
    assert runfolder.read_rows(path, "step")[0]["note"] == "a, b"


def test_a_cut_off_or_malformed_row_is_not_read_and_is_truncated_away(tmp_path):
    path = tmp_path / "m.csv"
    for s in (1, 2, 3):
        runfolder.append_row(path, FIELDS, {"step": s, "value": s / 10})
    with path.open("a", newline="") as fh:
        fh.write("x,y,z\r\n4,0.4")  # a malformed row, then one cut off mid-write
    assert [r["step"] for r in runfolder.read_rows(path, "step")] == ["1", "2", "3"]
    assert [r["step"] for r in runfolder.read_rows(path, "step", below=3)] == ["1", "2"]
    runfolder.truncate_rows(path, "step", 2)
    assert path.read_text().splitlines() == ["step,value,note", "1,0.1,", "2,0.2,"]
    runfolder.truncate_rows(tmp_path / "absent.csv", "step", 2)  # nothing to do
    assert not (tmp_path / "absent.csv").exists()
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
