"""Family options: small frozen dataclasses built from keyword overrides, checked once."""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from mrta_opt.errors import InputError
from mrta_opt.fields import number


def positive(obj: Any, *names: str) -> None:
    for name in names:
        number(getattr(obj, name), f"options.{name}", positive=True)


def nonneg(obj: Any, *names: str) -> None:
    for name in names:
        number(getattr(obj, name), f"options.{name}", nonneg=True)


def make_options(options_type: type, overrides: Mapping[str, Any]) -> Any:
    """``options_type(**overrides)``; unknown names and wrong types raise InputError."""
    fields = {f.name: f for f in dataclasses.fields(options_type)}
    for key in overrides:
        if key not in fields:
            raise InputError(f"options.{key}", f"unknown option (known: {', '.join(fields) or 'none'})")
    values = {}
    for key, v in overrides.items():
        if fields[key].type in ("int", int) and not (isinstance(v, int) and not isinstance(v, bool)):
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            else:
                raise InputError(f"options.{key}", f"expected an integer, got {v!r}")
        values[key] = v
    return options_type(**values)


def as_dict(options: Any) -> dict[str, Any]:
    return dataclasses.asdict(options)
