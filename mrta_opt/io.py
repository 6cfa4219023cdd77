"""JSON reading with one-line errors, and atomic writes (temp file + rename)."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from mrta_opt.errors import InputError


def _reject_constant(name: str) -> float:
    raise InputError("", f"non-standard JSON number {name!r} (NaN/Infinity are not allowed)")


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    # json keeps the last of repeated keys silently: a plan listing a robot twice would lose a route
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise InputError("", f"repeated key {key!r} in one JSON object")
        out[key] = value
    return out


def read_json(path: str | os.PathLike) -> Any:
    """Parse a JSON file; NaN/Infinity literals and malformed text raise :class:`InputError`."""
    return loads(read_text(path), source=str(path))


def read_text(path: str | os.PathLike) -> str:
    """A UTF-8 file's text; a missing, unreadable or binary file raises :class:`InputError`."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(str(p), "no such file") from None
    except IsADirectoryError:
        raise InputError(str(p), "is a directory, expected a JSON file") from None
    except UnicodeDecodeError as exc:
        raise InputError(str(p), f"not UTF-8 text ({exc.reason})") from None
    except OSError as exc:  # permissions, not-a-directory on the way, ...: still bad input
        raise InputError(str(p), f"cannot read ({exc.strerror or exc})") from None


def loads(text: str, source: str = "<json>") -> Any:
    try:
        return json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as exc:
        raise InputError(source, f"malformed JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    except InputError as exc:
        raise InputError(source, exc.problem) from None


def dumps(obj: Any) -> str:
    """Deterministic JSON text (sorted nothing: field order is the format's order)."""
    return json.dumps(obj, indent=2, allow_nan=False) + "\n"


def write_atomic(path: str | os.PathLike, data: str | bytes) -> None:
    """Write ``data`` to ``path`` so readers see either the old file or the whole new one."""
    p = Path(path)
    mode = "wb" if isinstance(data, bytes) else "w"
    if p.is_dir():
        raise InputError(str(p), "is a directory, expected a file path")
    try:  # an unusable output path is an argument error (one line, exit 2), not a crash
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    except OSError as exc:
        raise InputError(str(p), f"cannot write here ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, mode, **({} if mode == "wb" else {"encoding": "utf-8"})) as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
            # mkstemp makes 0600 files; give the result the permissions a plain open() would
            os.fchmod(fh.fileno(), 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_json(path: str | os.PathLike, obj: Any) -> None:
    write_atomic(path, dumps(obj))


def finite_or_none(x: float | None) -> float | None:
    """JSON-safe float: None for None/NaN/inf."""
    if x is None or not math.isfinite(x):
        return None
    return float(x)
