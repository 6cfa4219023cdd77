"""``import mrta_opt`` makes the Gymnasium id ``mrta/Dynamic-v0`` known without importing
gymnasium or the simulator: if gymnasium is loaded already the id is registered now (an
entry-point string, nothing imported), otherwise a one-shot import hook registers it right
after gymnasium itself is first imported. Nothing here may fail or slow the import down;
without gymnasium it does nothing."""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys
from typing import Any

ENV_ID = "mrta/Dynamic-v0"
ENTRY_POINT = "mrta_opt.dynamic.gym_env:DynamicAllocationEnv"


def register(gymnasium: Any) -> None:
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT)


class _Loader(importlib.abc.Loader):
    """Gymnasium's own loader, plus the registration once the package has run."""

    def __init__(self, loader: Any):
        self._loader = loader

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module) -> None:
        self._loader.exec_module(module)
        try:
            register(module)
        except Exception:  # a gymnasium without this API: no registration, never a failed import
            pass

    def __getattr__(self, name: str) -> Any:  # get_source, is_package, resource readers, ...
        return getattr(self._loader, name)


class _Hook(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)  # one shot; the other finders locate the real package
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.loader is not None:
            spec.loader = _Loader(spec.loader)
        return spec


def install() -> None:
    try:
        gym = sys.modules.get("gymnasium")
        if gym is not None:
            register(gym)
        elif not any(isinstance(f, _Hook) for f in sys.meta_path):
            sys.meta_path.insert(0, _Hook())
    except Exception:
        pass
