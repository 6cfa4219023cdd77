"""A params dataclass described field by field (``mrta solvers --params NAME``): name, type,
default, and meaning taken from the source: the ``#:`` comment lines right above a field,
else the comment at the end of its line (``population: int = 50  # paper``); a field on the
line right after a documented one shares its comment, marked ``(with mip_rel_gap) ...``
(``#: Relative / absolute MIP gap`` above ``mip_rel_gap`` and ``mip_abs_gap``)."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import io
import textwrap
import tokenize
from dataclasses import dataclass


@dataclass(frozen=True)
class FieldDoc:
    name: str
    type: str
    default: str
    meaning: str


def _comments(source: str) -> dict[int, str]:
    """Line number (1-based) -> the comment text on that line."""
    out = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            out[tok.start[0]] = tok.string
    return out


def _meanings(cls: type) -> dict[str, str]:
    try:
        source = textwrap.dedent(inspect.getsource(cls))
    except (OSError, TypeError):  # built in a REPL, or no source shipped
        return {}
    tree = ast.parse(source)
    comments = _comments(source)
    lines = source.splitlines()
    body = next((n for n in tree.body if isinstance(n, ast.ClassDef)), None)
    out: dict[str, str] = {}
    prev: tuple[int, str, str] | None = None  # (last line, name, #: meaning) of the documented field before
    for node in body.body if body else ():
        if not (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)):
            prev = None
            continue
        above, ln = [], node.lineno - 1
        while ln >= 1 and lines[ln - 1].strip().startswith("#:"):
            above.insert(0, lines[ln - 1].strip()[2:].strip())
            ln -= 1
        meaning = None
        if above:
            meaning = " ".join(above)
            prev = (node.end_lineno, node.target.id, meaning)
        elif node.end_lineno in comments:
            out[node.target.id] = comments[node.end_lineno].lstrip("#").strip()
            prev = None
        elif prev is not None and prev[0] == node.lineno - 1:
            meaning = f"(with {prev[1]}) {prev[2]}"
            prev = (node.end_lineno, prev[1], prev[2])
        else:
            prev = None
        if meaning is not None:
            out[node.target.id] = meaning
    return out


def _type_name(t: object) -> str:
    return t if isinstance(t, str) else getattr(t, "__name__", str(t))


def field_docs(params_type: type) -> list[FieldDoc]:
    meanings: dict[str, str] = {}
    for base in reversed(params_type.__mro__):  # inherited fields are documented in their own class
        if dataclasses.is_dataclass(base):
            meanings.update(_meanings(base))
    out = []
    for f in dataclasses.fields(params_type):
        if f.default is not dataclasses.MISSING:
            default = repr(f.default)
        elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            default = repr(f.default_factory())  # type: ignore[misc]
        else:
            default = "(required)"
        out.append(FieldDoc(f.name, _type_name(f.type), default, meanings.get(f.name, "")))
    return out
