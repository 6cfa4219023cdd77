"""The run folder every trainer on :mod:`learned.kit.loop` writes (three-layer, sac-flat,
sequence, nco): the checks before a run starts, the CSV logs, ``run.json``, and
the stop request of SIGINT / SIGTERM. What a run folder holds: ``checkpoint.pt`` (what the
solver loads), ``resume.pt`` (what ``--resume`` continues from), ``metrics.csv`` (one row per
episode or logged step), ``eval.csv`` (held-out evaluations), ``curve.png`` and ``run.json``
(the command, the progress and the config); every file is replaced atomically.

- :func:`check_fresh` — a fresh run never replaces one: a folder that already holds a run's
  files is refused, naming ``-o`` and ``--resume``.
- :func:`check_resumable` — ``--resume`` with nothing to resume from is refused (``mrta
  train``; library callers that mean "resume if there is a run" do not ask for it).
- :func:`keep_input` — whether a file the trainer writes is the config it was given (then it
  is left alone: ``--config DIR/config.toml -o DIR`` never rewrites its input).
- :func:`write_csv` / :func:`write_run_json` — a whole log, or the run's record, written atomically
  (the paper harness snapshots a run folder with hard links, so files are replaced, never
  appended to in place, by the kit's loop).
- :func:`read_rows` — a log's complete rows read back (a cut-off or malformed row is left
  out), so a run resumes with the rows its resume point covers.
- :class:`StopRequest` — SIGINT / SIGTERM ask the loop to stop at its next safe point, where it
  writes its resume state; :func:`interrupted_line` is what the trainer then returns.

This module does not import torch (the CSV and folder pieces are plain files).
"""

from __future__ import annotations

import csv
import io
import os
import signal
import threading
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from mrta_opt.errors import InputError
from mrta_opt.io import write_atomic

__all__ = [
    "RUN_FILES",
    "StopRequest",
    "check_fresh",
    "check_resumable",
    "interrupted_line",
    "keep_input",
    "read_rows",
    "write_csv",
    "write_run_json",
]

#: Files that say a folder holds a run (any trainer's).
RUN_FILES = (
    "resume.pt",
    "checkpoint.pt",
    "last.pt",
    "metrics.csv",
    "eval.csv",
    "validation.csv",
    "scalars.csv",
    "run.json",
)


def check_fresh(out: Path, files: Iterable[str] = RUN_FILES) -> None:
    """InputError when ``out`` already holds a run (one of ``files``): a fresh run would replace it."""
    held = [name for name in files if (out / name).exists()]
    if held:
        raise InputError(
            "-o",
            f"{out} already holds a run ({', '.join(held[:3])}); pass --resume to continue it, or choose another -o",
        )


def check_resumable(out: Path, marker: str = "resume.pt", alternatives: Sequence[str] = ()) -> None:
    """InputError when ``out`` has neither ``marker`` nor one of ``alternatives`` to resume from."""
    if any((out / name).is_file() for name in (marker, *alternatives)):
        return
    if not out.exists():
        why = f"{out} does not exist"
    elif out.is_dir() and not any(out.iterdir()):
        why = f"{out} is empty"
    else:
        why = f"no {out / marker}" + (f" (nor {', '.join(alternatives)})" if alternatives else "")
    raise InputError("--resume", f"nothing to resume: {why}; drop --resume to start a fresh run there")


def keep_input(path: Path, config: str | os.PathLike | None) -> bool:
    """Whether ``path`` (an output) is the input config file itself: it is then not rewritten."""
    if config is None:
        return False
    try:
        return path.exists() and Path(config).exists() and os.path.samefile(path, config)
    except OSError:
        return False


# ---------------------------------------------------------------------------------- CSV logs
def write_csv(path: Path, fields: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> None:
    """A whole CSV log (header and ``rows``; a column a row lacks is empty), written atomically."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(fields), extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({c: r.get(c, "") for c in fields})
    write_atomic(path, buf.getvalue())


def write_run_json(out: Path, record: Mapping[str, Any]) -> None:
    """``out/run.json``: what made the run and how far it got (one JSON object), atomically."""
    import json

    write_atomic(out / "run.json", json.dumps(dict(record), indent=1) + "\n")


def _complete_lines(path: Path) -> list[str]:
    """The file's lines that end in a newline (a cut-off last line is left out), ends kept."""
    text = path.read_bytes().decode("utf-8", errors="replace")
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith(("\n", "\r")):
        lines.pop()
    return lines


def _good(line: str, width: int, key_at: int) -> int | None:
    """The integer key of a complete row of ``width`` fields, else None."""
    try:
        cells = next(csv.reader([line]))
        return int(cells[key_at]) if len(cells) == width else None
    except (StopIteration, ValueError, IndexError, csv.Error):
        return None


def read_rows(path: Path, key: str, below: int | None = None) -> list[dict[str, str]]:
    """The complete rows of a CSV log whose integer ``key`` is ``< below`` (all, with None);
    rows that are cut off or malformed are skipped. A missing or empty file has none."""
    if not path.is_file():
        return []
    lines = _complete_lines(path)
    if not lines:
        return []
    header = next(csv.reader([lines[0]]), [])
    if key not in header:
        return []
    at = header.index(key)
    out = []
    for line in lines[1:]:
        v = _good(line, len(header), at)
        if v is not None and (below is None or v < below):
            out.append(dict(zip(header, next(csv.reader([line])))))
    return out


# ------------------------------------------------------------------------------- stop request
class StopRequest:
    """While entered (on the main thread), SIGINT and SIGTERM do not kill the run: they set
    ``signum``, which the training loop reads at its next safe point, writes its resume state
    and returns. The first signal puts the previous handlers back, so a second one stops the
    process at once (every file is written atomically, so nothing is half-written)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, enabled: bool = True):
        self.enabled = enabled and threading.current_thread() is threading.main_thread()
        self.signum: int | None = None
        self._old: dict[int, Any] = {}

    def __bool__(self) -> bool:
        return self.signum is not None

    def _handle(self, signum: int, frame: Any) -> None:
        self.signum = signum
        self._restore()

    def _restore(self) -> None:
        for s, old in self._old.items():
            signal.signal(s, old)
        self._old = {}

    def __enter__(self) -> StopRequest:
        if self.enabled:
            for s in self.SIGNALS:
                self._old[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc: Any) -> None:
        self._restore()

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum is not None else ""

    @property
    def exit_status(self) -> int:
        """128 + the signal's number (130 for SIGINT, 143 for SIGTERM), as a shell reports it."""
        return 128 + int(self.signum or 0)


def interrupted_line(stop: StopRequest, unit: str, at: int, out: Path, state: str = "resume.pt") -> str:
    """``interrupted (SIGINT) at episode 37, state saved in runs/x/resume.pt`` (``mrta train``
    adds the command that resumes it)."""
    return f"interrupted ({stop.name}) at {unit} {at}, state saved in {out / state}"
