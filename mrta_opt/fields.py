"""Checks of single input fields, shared by every parser (instance, solution, family options,
policy and solver parameters): each raises :class:`InputError` naming the field.

JSON gives ``true`` as a Python bool, which is an int: every check here refuses bools where a
number is meant, so ``"reward": true`` is an error rather than a reward of 1.
"""

from __future__ import annotations

import difflib
import math
import numbers
import operator
from typing import Any, Collection, Mapping

from mrta_opt.errors import InputError


def is_number(x: Any) -> bool:
    """A finite int or float (not a bool); an int beyond every float (``10**400``) is not."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:
        return False


def number(x: Any, where: str, *, nonneg: bool = False, positive: bool = False) -> float:
    """``x`` as a finite float; ``nonneg``/``positive`` add the sign requirement."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise InputError(where, f"expected a number, got {type(x).__name__} {x!r}"[:200])
    try:
        v = float(x)
    except OverflowError:  # an int beyond any float (10**400)
        raise InputError(where, f"number out of range (about 10^{int(abs(x).bit_length() * 0.30103)})") from None
    if not math.isfinite(v):
        raise InputError(
            where, "NaN or infinity is not allowed (a number beyond the float range, such as 1e400, reads as infinity)"
        )
    if nonneg and v < 0:
        raise InputError(where, f"negative value {v}")
    if positive and v <= 0:
        raise InputError(where, f"expected a positive number, got {v}")
    return v


def integer(x: Any, where: str, *, low: int | None = None, high: int | None = None) -> int:
    """``x`` as an int (Python or numpy integer, not a bool) within ``[low, high]``."""
    try:
        value = None if isinstance(x, bool) else operator.index(x)
    except TypeError:
        value = None
    if value is None:
        raise InputError(where, f"expected an integer, got {type(x).__name__} {x!r}"[:200])
    if (low is not None and value < low) or (high is not None and value > high):
        want = (
            f"in [{low}, {high}]"
            if low is not None and high is not None
            else f">= {low}"
            if low is not None
            else f"<= {high}"
        )
        raise InputError(where, f"expected an integer {want}, got {value}")
    return value


def json_integer(x: Any, where: str, *, low: int | None = None, high: int | None = None) -> int:
    """An integer field of a JSON document, read as JSON Schema reads ``"integer"``: a whole
    number written ``2.0`` is the integer 2 (``2.5``, ``true`` and ``"2"`` are not integers)."""
    if isinstance(x, float) and math.isfinite(x) and x.is_integer():
        x = int(x)
    return integer(x, where, low=low, high=high)


def seed(x: Any, where: str = "seed") -> int:
    """A seed for ``np.random.default_rng``, which takes only integers >= 0 (a negative one
    would otherwise surface as a traceback deep inside a solver)."""
    return integer(x, where, low=0)


#: The longest time limit any command or solver accepts (a day): pyvrp never stops on an
#: infinite one, OR-Tools overflows on huge ones, and the bench's hard kill limit scales with it.
MAX_TIME_LIMIT = 86_400.0


def time_limit(x: Any, where: str = "time_limit") -> float:
    """A time limit in seconds: a finite number in (0, MAX_TIME_LIMIT] (not inf, NaN, 1e308)."""
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        raise InputError(where, f"expected a number of seconds, got {type(x).__name__} {x!r}"[:200])
    try:
        v = float(x)
    except OverflowError:
        v = math.inf
    if not (0 < v <= MAX_TIME_LIMIT):  # also refuses NaN
        raise InputError(where, f"expected a number of seconds in (0, {MAX_TIME_LIMIT:g}], got {x!r}"[:200])
    return v


def unicode_text(x: str, where: str) -> str:
    """``x`` if it is Unicode text: a lone surrogate (JSON ``"\\udc80"``, or a non-UTF-8 file
    name decoded with ``surrogateescape``) cannot be written as UTF-8, so a name or id holding
    one would crash every later print, database row or file name built from it."""
    try:
        x.encode("utf-8")
    except UnicodeEncodeError as exc:
        bad = x[exc.start]
        raise InputError(
            where,
            f"{ascii(x)[:80]} holds a lone surrogate {ascii(bad)[1:-1]} at position "
            f"{exc.start}: not Unicode text (write the character itself, or a surrogate pair)",
        ) from None
    return x


def file_name(path: Any, where: str | None = None) -> None:
    """InputError naming ``path`` (as :func:`os.fsencode` gives its bytes) when its name is
    not UTF-8: such names are refused, not skipped (a set silently losing a file is worse)."""
    import os

    text = os.fspath(path)
    if isinstance(text, bytes):
        try:
            text.decode("utf-8")
            return
        except UnicodeDecodeError:
            pass
    else:
        try:
            text.encode("utf-8")
            return
        except UnicodeEncodeError:
            pass
    shown = repr(os.fsencode(path))
    raise InputError(
        where or shown,
        f"{shown if where else 'file name'} is not UTF-8; rename the file "
        "(every name the toolkit records or prints must be Unicode text)",
    )


def require(obj: Mapping, key: str, where: str) -> Any:
    """``obj[key]``; ``where`` is the path prefix of ``obj`` (``"robots[2]."``, or ``""``)."""
    if key not in obj:
        raise InputError(f"{where}{key}" if where else key, "missing field")
    return obj[key]


def optional(obj: Mapping, key: str, default: Any) -> Any:
    """``obj[key]``, with ``default`` for a missing key or ``null``."""
    v = obj.get(key, default)
    return default if v is None else v


def document(data: Any, fmt: str) -> dict:
    """``data`` if it is a JSON object tagged ``"format": fmt`` (every file format starts so)."""
    if not isinstance(data, dict):
        raise InputError("", f"expected a JSON object ({fmt}), got {type(data).__name__}")
    tag = data.get("format")
    if tag is None:
        raise InputError("format", f"missing format tag (expected {fmt!r})")
    if tag != fmt:
        raise InputError("format", f"expected {fmt!r}, got {tag!r}")
    return data


def typed(value: Any, annotation: Any, where: str) -> Any:
    """``value`` checked against a dataclass field's annotation, for overrides read from JSON.

    Plain ``int``/``float``/``bool``/``str`` (optionally ``| None``) are checked; a whole float
    (``2.0``) counts as an int, an int as a float. Other annotations pass ``value`` through,
    for the dataclass's own ``__post_init__`` to judge.
    """
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", str(annotation))
    parts = [p.strip() for p in text.split("|")]
    kinds = [p for p in parts if p != "None"]
    if value is None and "None" in parts:
        return None
    if len(kinds) != 1 or kinds[0] not in ("int", "float", "bool", "str"):
        return value
    kind = kinds[0]
    if kind == "bool":
        if not isinstance(value, bool):
            raise InputError(where, f"expected true or false, got {value!r}"[:200])
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise InputError(where, f"expected a string, got {value!r}"[:200])
        return value
    if kind == "int":
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        return integer(value, where)
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 2**1023:  # beyond any float
        raise InputError(where, f"number out of range (about 10^{int(abs(value).bit_length() * 0.30103)})")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        raise InputError(where, f"expected a number, got {type(value).__name__} {value!r}"[:200])
    return value  # as given: an int stays an int in manifests and params records


#: Keys starting with one of these are extensions (FORMATS.md, "Unknown fields"): readers
#: ignore them and never validate them; any other key a format does not define is an error.
EXTENSION_PREFIXES = ("x-", "x_")


def known_keys(obj: Mapping, allowed: Collection[str], where: str) -> None:
    """Refuse a key of ``obj`` that is neither one of ``allowed`` nor an extension
    (:data:`EXTENSION_PREFIXES`), so a misspelt optional field (``"activation_cst"``) is an
    error instead of silently taking its default. ``where`` as for :func:`require`."""
    unknown = [k for k in obj if k not in allowed and not (isinstance(k, str) and k.startswith(EXTENSION_PREFIXES))]
    if not unknown:
        return
    name = lambda k: str(k)[:60] if str(k).isprintable() else repr(str(k))[:60]  # noqa: E731  one line
    first = name(unknown[0])
    more = ""
    if len(unknown) > 1:
        shown = ", ".join(name(k) for k in unknown[1:4]) + (", ..." if len(unknown) > 4 else "")
        more = f" (also unknown: {shown})"
    hint = difflib.get_close_matches(str(unknown[0])[:100], sorted(allowed), n=1)
    hint_s = f"; did you mean {hint[0]!r}?" if hint else ""
    prefixes = " or ".join(repr(p) for p in EXTENSION_PREFIXES)
    raise InputError(
        f"{where}{first}", f"unknown field{more}{hint_s} (extensions must start with {prefixes}; see FORMATS.md)"
    )
