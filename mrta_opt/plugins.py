"""Plugins: the entry-point groups through which other packages add solvers
(``mrta_opt.solvers``), policies (``mrta_opt.policies``) and trainers (``mrta_opt.trainers``),
and the one loader of a ``module:attr`` target, with the one error for a plugin that fails
to import. ``mrta_opt`` never imports a plugin's package (``learned/``) by name.
"""

from __future__ import annotations

import importlib
import importlib.metadata
from typing import Any

from mrta_opt.errors import InputError

SOLVERS = "mrta_opt.solvers"
POLICIES = "mrta_opt.policies"
TRAINERS = "mrta_opt.trainers"


def entry_points(group: str) -> dict[str, str]:
    """name -> ``module:attr`` target of every installed entry point of ``group`` (the first
    one found wins when two distributions offer one name). Nothing is imported."""
    found: dict[str, str] = {}
    for ep in importlib.metadata.entry_points(group=group):
        found.setdefault(ep.name, ep.value)
    return found


def load_target(target: str) -> Any:
    """The object ``module:attr`` names; raises ImportError (an AttributeError too becomes
    one: a target naming nothing is as unavailable as a module that fails to import)."""
    module, _, attr = target.partition(":")
    obj: Any = importlib.import_module(module)
    for part in attr.split(".") if attr else ():
        try:
            obj = getattr(obj, part)
        except AttributeError as exc:
            raise ImportError(f"{target}: {exc}") from None
    return obj


def load(target: str, *, kind: str, name: str, field: str | None = None) -> Any:
    """:func:`load_target`, with a plugin that fails to import (or a missing attribute) as
    the one ``InputError`` line ``<kind> '<name>' is not available here: <why>``."""
    try:
        return load_target(target)
    except ImportError as exc:
        raise InputError(field or kind, f"{kind} {name!r} is not available here: {exc}") from None
