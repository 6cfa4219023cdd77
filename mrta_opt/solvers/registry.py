"""Solver registry: built-ins by name, plus plugins from the ``mrta_opt.solvers`` entry point group.

``learned/`` (and any user package) registers there; ``mrta_opt`` never imports it directly.
"""

from __future__ import annotations

import functools
import importlib.util
from dataclasses import dataclass

from mrta_opt import plugins
from mrta_opt.errors import InputError
from mrta_opt.solvers.base import Solver

ENTRY_POINT_GROUP = plugins.SOLVERS

#: name -> "module:Class" (imported lazily, so listing solvers stays cheap).
BUILTIN: dict[str, str] = {
    "milp": "mrta_opt.solvers.milp:MilpSolver",
    "bnp": "mrta_opt.solvers.colgen.bnp:BnpSolver",
    "cpsat": "mrta_opt.solvers.exact_cpsat:CpSatSolver",
    "brute-force": "mrta_opt.solvers.brute_force:BruteForceSolver",
    "ortools": "mrta_opt.solvers.ortools_routing:OrToolsSolver",
    "pyvrp": "mrta_opt.solvers.pyvrp_solver:PyVrpSolver",
    "greedy": "mrta_opt.solvers.greedy:GreedySolver",
    "ga": "mrta_opt.solvers.ga:GaSolver",
    "pso": "mrta_opt.solvers.pso:PsoSolver",
    "auction": "mrta_opt.solvers.auction:AuctionSolver",
    "cbba": "mrta_opt.solvers.cbba:CbbaSolver",
}


@dataclass(frozen=True)
class SolverInfo:
    name: str
    target: str
    builtin: bool


@functools.lru_cache(maxsize=1)
def _plugins() -> tuple[tuple[str, str], ...]:
    """(name, target) of the installed entry points, read once per process (scanning the
    installed distributions costs ~10 ms, and every solve looks its solver up)."""
    return tuple(plugins.entry_points(ENTRY_POINT_GROUP).items())


def catalogue() -> dict[str, SolverInfo]:
    """Every registered solver by name: the built-ins, then the plugins' entry points."""
    cat = {n: SolverInfo(n, t, True) for n, t in BUILTIN.items()}
    for name, target in _plugins():
        cat.setdefault(name, SolverInfo(name, target, False))
    return cat


def names() -> list[str]:
    return list(catalogue())


def missing_requirement(obj: object) -> str | None:
    """Why ``obj`` (a solver class or a policy factory) cannot run here, or None.

    A plugin declares the modules it imports only when it runs in ``requires`` (e.g.
    ``("torch",)``) and what to install in ``requires_hint``; listing and loading the plugin
    stays cheap, and a missing module becomes that one line instead of a traceback later.
    """
    for module in getattr(obj, "requires", ()) or ():
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):  # a parent package missing, or a module without a spec
            found = False
        if not found:
            return getattr(obj, "requires_hint", None) or f"needs the module {module!r}, which is not installed"
    return None


def get(name: str) -> Solver:
    """A fresh solver object by registered name; raises InputError for unknown names."""
    cat = catalogue()
    if name not in cat:
        raise InputError("solver", f"unknown solver {name!r} (known: {', '.join(cat)})")
    cls = plugins.load(cat[name].target, kind="solver", name=name)
    missing = missing_requirement(cls)
    if missing is not None:
        raise InputError("solver", f"solver {name!r} {missing}")
    return cls()


def describe() -> list[tuple[str, str]]:
    """(name, one-line description) for every registered solver; unavailable ones say why."""
    rows = []
    for name, info in catalogue().items():
        try:
            cls = plugins.load_target(info.target)
            missing = missing_requirement(cls)
            rows.append((name, cls.description if missing is None else f"{cls.description} [{missing}]"))
        except ImportError as exc:
            rows.append((name, f"(unavailable: {exc})"))
    return rows
