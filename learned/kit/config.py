"""The config base every learned method's training config derives from: a frozen dataclass
read from TOML (``mrta train --config``) or a dict (a checkpoint's record), whose unknown keys
are one :class:`~mrta_opt.errors.InputError` naming the key, written back as plain JSON/TOML
values (tuples as lists, nested configs as tables). A method's config adds its fields and
their checks (``__post_init__``); ``method`` names the trainer ``mrta train`` runs."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Callable, ClassVar, Mapping, TypeVar

from mrta_opt.errors import InputError
from mrta_opt.io import read_toml

C = TypeVar("C", bound="ConfigBase")


def _plain(v: Any) -> Any:
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


class ConfigBase:
    """Mixed into a ``@dataclass(frozen=True)`` config. ``nested`` maps a field holding a
    sub-config to the function that reads its table (``(data, source) -> config``)."""

    nested: ClassVar[Mapping[str, Callable[[Any, str], Any]]] = {}

    def to_dict(self) -> dict[str, Any]:
        return {k: _plain(v) for k, v in dataclasses.asdict(self).items()}  # type: ignore[call-overload]

    @classmethod
    def from_dict(cls: type[C], data: Mapping[str, Any], source: str = "config") -> C:
        known = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        for key in data:
            if key not in known:
                raise InputError(f"{source}.{key}", f"unknown setting (known: {', '.join(sorted(known))})")
        values = dict(data)
        for name, parse in cls.nested.items():
            if name in values:
                values[name] = parse(values[name], f"{source}.{name}")
        return cls(**values)

    @classmethod
    def from_toml(cls: type[C], path: str | Path) -> C:
        return cls.from_dict(read_toml(path), source=Path(path).name)  # (size-capped: /dev/zero is one line)

    def replace(self: C, **changes: Any) -> C:
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]

    def changed(self, other: ConfigBase, allowed: tuple[str, ...] = ()) -> list[str]:
        """``field = value`` of ``other`` for the fields it differs from this one in, ``allowed`` aside."""
        mine, theirs = self.to_dict(), other.to_dict()
        return [f"{k} = {theirs.get(k)!r}" for k in mine if k not in allowed and mine[k] != theirs.get(k)]


#: The committed training configs: ``learned/configs/<method folder>/<stem>.toml``.
CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def config_path(stem: str) -> Path:
    """The committed config named ``stem`` (e.g. ``"paper-static"``), in its method's folder."""
    hits = sorted(CONFIGS.glob(f"*/{stem}.toml"))
    if len(hits) != 1:
        raise KeyError(f"config {stem!r}: {len(hits)} files named {stem}.toml under {CONFIGS}")
    return hits[0]


def config_hint(stem: str) -> str:
    """``learned/configs/<folder>/<stem>.toml``: the path a message tells a user to train with."""
    try:
        return f"learned/configs/{config_path(stem).parent.name}/{stem}.toml"
    except KeyError:
        return f"learned/configs/{stem}.toml"
