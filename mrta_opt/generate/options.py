"""Family options: small frozen dataclasses built from keyword overrides, checked once."""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from mrta_opt.errors import InputError
from mrta_opt.fields import number, typed


def positive(obj: Any, *names: str) -> None:
    for name in names:
        number(getattr(obj, name), f"options.{name}", positive=True)


def nonneg(obj: Any, *names: str) -> None:
    for name in names:
        number(getattr(obj, name), f"options.{name}", nonneg=True)


def ordered(obj: Any, *pairs: tuple[str, str]) -> None:
    """Each ``(low, high)`` pair of range bounds has ``low <= high`` (the error names ``low``,
    the field most often mistyped first); numpy would otherwise fail deep in the generator."""
    for low, high in pairs:
        if getattr(obj, low) > getattr(obj, high):
            raise InputError(f"options.{low}", f"expected <= {high} ({getattr(obj, high)}), got {getattr(obj, low)}")


def make_options(options_type: type, overrides: Mapping[str, Any]) -> Any:
    """``options_type(**overrides)``; unknown names and wrong types raise InputError."""
    fields = {f.name: f for f in dataclasses.fields(options_type)}
    for key in overrides:
        if key not in fields:
            raise InputError(f"options.{key}", f"unknown option (known: {', '.join(fields) or 'none'})")
    return options_type(**{key: typed(v, fields[key].type, f"options.{key}") for key, v in overrides.items()})


def as_dict(options: Any) -> dict[str, Any]:
    return dataclasses.asdict(options)
