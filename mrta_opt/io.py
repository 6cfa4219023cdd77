"""JSON reading with one-line errors and a size cap (:mod:`mrta_opt.limits`), and atomic
writes (temp file + rename; into an existing device, FIFO or other non-regular file, in place)."""

from __future__ import annotations

import json
import math
import os
import stat
import sys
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


def read_text(path: str | os.PathLike, what: str = "a JSON file") -> str:
    """A UTF-8 file's text; a missing, unreadable, binary or over-large file (more than
    :func:`mrta_opt.limits.max_input_bytes`) raises :class:`InputError` (``what`` the file
    should have been, for a directory's message)."""
    from mrta_opt.limits import ENV_MAX_INPUT_BYTES, max_input_bytes, size_text

    from mrta_opt.fields import file_name

    p = Path(path)
    file_name(p)
    cap = max_input_bytes()
    too_big = f"larger than the input limit of {size_text(cap)} (set {ENV_MAX_INPUT_BYTES} to raise it)"
    try:
        with open(p, "rb") as fh:
            st = os.fstat(fh.fileno())
            if stat.S_ISREG(st.st_mode) and st.st_size > cap:
                raise InputError(str(p), too_big)
            data = fh.read(cap + 1)  # a device or pipe (/dev/zero) says nothing of its size
        if len(data) > cap:
            raise InputError(str(p), too_big)
        return data.decode("utf-8")
    except FileNotFoundError:
        raise InputError(str(p), "no such file") from None
    except IsADirectoryError:
        raise InputError(str(p), f"is a directory, expected {what}") from None
    except UnicodeDecodeError as exc:
        raise InputError(str(p), f"not UTF-8 text ({exc.reason})") from None
    except OSError as exc:  # permissions, not-a-directory on the way, ...: still bad input
        raise InputError(str(p), f"cannot read ({exc.strerror or exc})") from None


def _int(text: str) -> int | float:
    # An integer beyond every float reads as infinity, as a float literal such as 1e400 does, so
    # the field that holds it is named (``tasks[0].reward: NaN or infinity is not allowed``) and
    # an extension holding one is ignored like any extension; Python's int() would also refuse
    # more than 4300 digits with a ValueError, so long texts are never converted
    digits = len(text.lstrip("-"))
    value = int(text) if digits <= 400 else None
    if value is None or abs(value) > sys.float_info.max:
        return -math.inf if text.startswith("-") else math.inf
    return value


def loads(text: str, source: str = "<json>") -> Any:
    try:
        return json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_unique_keys, parse_int=_int)
    except json.JSONDecodeError as exc:
        raise InputError(source, f"malformed JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    except InputError as exc:
        raise InputError(source, exc.problem) from None
    except RecursionError:
        raise InputError(source, "JSON nested too deeply") from None
    except ValueError as exc:  # e.g. a number the parser cannot convert
        raise InputError(source, f"malformed JSON ({exc})"[:300]) from None


def dumps(obj: Any) -> str:
    """Deterministic JSON text (sorted nothing: field order is the format's order)."""
    return json.dumps(obj, indent=2, allow_nan=False) + "\n"


#: Prefix of :func:`write_atomic`'s temporary files (in the target's folder, ending ``.tmp``).
TEMP_PREFIX = ".mrta-"


def write_atomic(path: str | os.PathLike, data: str | bytes) -> None:
    """Write ``data`` to ``path`` so readers see either the old file or the whole new one.

    An existing non-regular file (``/dev/null``, a FIFO, a terminal) is written in place, as
    ``sort -o`` and ``tee`` do, and ``/dev/stdout`` (``/dev/fd/N``) is written through this
    process's descriptor: renaming over them would replace the device, pipe or ``/dev`` link
    with a regular file (as root, even ``/dev/null``).
    """
    from mrta_opt.fields import file_name

    p = Path(path)
    file_name(p)
    mode = "wb" if isinstance(data, bytes) else "w"
    if p.is_dir():
        raise InputError(str(p), "is a directory, expected a file path")
    try:
        st = os.stat(p)
    except OSError:
        st = None
    fd = _descriptor(p)
    if fd is not None:  # /dev/stdout and the like: this process's own descriptor, shared offset
        _write_fd(p, fd, data.encode("utf-8") if isinstance(data, str) else data)
        return
    if st is not None and not stat.S_ISREG(st.st_mode):
        _write_in_place(p, data.encode("utf-8") if isinstance(data, str) else data)
        return
    try:  # an unusable output path is an argument error (one line, exit 2), not a crash
        p.parent.mkdir(parents=True, exist_ok=True)
        # a short temp name: ".{name}.XXXXXXXX.tmp" of a legal 245-byte name would pass the
        # 255-byte limit on a file name
        fd, tmp = tempfile.mkstemp(prefix=TEMP_PREFIX, suffix=".tmp", dir=p.parent)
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
    except BaseException as exc:
        try:  # nothing half-written: the target keeps its old content (or stays absent)
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):  # disk full, quota, read-only file system, I/O error
            raise InputError(str(p), f"cannot write ({exc.strerror or exc})") from None
        raise


def _descriptor(p: Path) -> int | None:
    """The number of this process's open descriptor that ``p`` leads to (``/dev/stdout``,
    ``/dev/fd/1``, ``/proc/self/fd/1``), else None. Renaming over such a path would replace
    the link in ``/dev``, and a fresh open would not share the descriptor's offset (so
    ``-o /dev/stdout > out.json`` would lose the output under later prints)."""
    own = (f"/proc/{os.getpid()}/fd", "/proc/self/fd", "/proc/thread-self/fd")
    q = os.path.abspath(p)
    for _ in range(40):
        folder, name = os.path.split(q)
        real = os.path.realpath(folder)
        if name.isdigit() and (real in own or real.startswith(f"/proc/{os.getpid()}/task/")):
            return int(name)
        if not os.path.islink(q):
            return None
        q = os.path.join(folder, os.readlink(q))
    return None


def _write_fd(p: Path, fd: int, data: bytes) -> None:
    import sys

    for stream in (sys.stdout, sys.stderr):  # what was printed before comes first
        try:
            if stream is not None and stream.fileno() == fd:
                stream.flush()
        except (OSError, ValueError, AttributeError):
            pass
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view) :]
    except OSError as exc:  # /dev/full, a closed pipe, a closed descriptor
        raise InputError(str(p), f"cannot write ({exc.strerror or exc})") from None


def _write_in_place(p: Path, data: bytes) -> None:
    try:
        with open(p, "wb") as fh:
            fh.write(data)
            fh.flush()
    except OSError as exc:  # /dev/full, a closed pipe, ...
        raise InputError(str(p), f"cannot write ({exc.strerror or exc})") from None


def refuse_overwrite(
    output: str | os.PathLike | None, inputs: dict[str, str | os.PathLike | None], flag: str = "-o"
) -> None:
    """InputError when ``output`` is one of the ``inputs`` (name -> path) as a regular file:
    writing the result there would destroy what was read."""
    if output is None:
        return
    for name, inp in inputs.items():
        if inp is None:
            continue
        same = False
        # as given, and as spelt once missing folders are made (a/missing/../x is a/x)
        for out in (output, os.path.normpath(os.path.abspath(output))):
            try:
                same = same or (os.path.samefile(out, inp) and stat.S_ISREG(os.stat(out).st_mode))
            except OSError:  # either does not exist (yet): not the same file
                pass
        if same:
            raise InputError(flag, f"{output} is the {name} file; write the output elsewhere")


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


def read_toml(path: str | os.PathLike) -> dict[str, Any]:
    """A TOML file as a dict; a missing, unreadable, over-large (:func:`read_text`'s cap:
    ``--config /dev/zero`` read forever) or malformed file is one InputError line."""
    import tomllib

    p = Path(path)
    try:
        return tomllib.loads(read_text(p, what="a TOML file"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(str(p), f"malformed TOML: {exc}") from None
