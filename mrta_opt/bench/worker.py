"""What a worker process does with one job: parse the instance, run the solver, return plain data.

Workers never touch the store; the parent re-checks the plan with the evaluator and writes it.
Everything here is picklable and importable on a fresh interpreter (spawn, Ray workers).
"""

from __future__ import annotations

import ctypes
import os
import platform
import signal
import sys
import threading
import time
import traceback
from dataclasses import dataclass
from functools import lru_cache
from importlib.metadata import PackageNotFoundError, version
from typing import Any, Mapping

from mrta_opt.instance import Instance
from mrta_opt.io import finite_or_none, loads
from mrta_opt.solvers.base import Unsupported, normalise_routes
from mrta_opt.solvers.run import solve

#: Packages whose versions every row records.
VERSIONED_PACKAGES = ("mrta-opt", "numpy", "highspy", "ortools", "pyvrp", "cvxpy", "torch")


@dataclass(frozen=True)
class Payload:
    """A job as shipped to a worker: the instance as JSON text, the solver by name (or a
    picklable Solver object), and the run settings."""

    index: int
    instance_sha256: str
    instance_text: str
    solver: Any
    params: Mapping[str, Any] | None
    seed: int
    time_limit: float
    kind: str = "static"


#: prctl(2) option: the signal a process gets when its parent dies (Linux).
PR_SET_PDEATHSIG = 1


def watch_parent(parent_pid: int, interval: float = 1.0) -> None:
    """Pool-worker initializer: the worker exits when the process that started it dies
    (a SIGKILLed bench left its workers running for ever, re-parented to PID 1). On Linux the
    kernel sends SIGKILL (``prctl(PR_SET_PDEATHSIG)``); everywhere a daemon thread checks every
    ``interval`` seconds that the parent is still ``parent_pid``."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the thread below still watches
    if os.getppid() != parent_pid:  # it died before prctl took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(interval)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="mrta-watch-parent", daemon=True).start()


@lru_cache(maxsize=1)
def package_versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {}
    for pkg in VERSIONED_PACKAGES:
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = None
    return out


@lru_cache(maxsize=16)
def _instance(sha256: str, text: str) -> Instance:
    # Keyed by sha too so the cache lookup hashes a short string first.
    return Instance.from_dict(loads(text, source=f"instance {sha256[:12]}"))


def run_payload(p: Payload) -> dict[str, Any]:
    """Run one job; solver refusals and exceptions become a result, never a worker crash."""
    base = {"index": p.index, "versions": package_versions(), "host": f"{platform.node()}:{os.getpid()}"}
    try:
        inst = _instance(p.instance_sha256, p.instance_text)
        if p.kind == "dynamic":
            return {**base, **_run_episode(inst, p)}
        return {**base, **_run_static(inst, p)}
    except Unsupported as exc:
        return {**base, "status": "refused", "error": str(exc)}
    except Exception as exc:  # a solver bug must not take the run down: record it instead
        return {
            **base,
            "status": "error",
            "error": "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))[-4000:],
        }


def _run_static(inst: Instance, p: Payload) -> dict[str, Any]:
    sol, raw = solve(p.solver, inst, time_limit=p.time_limit, seed=p.seed, params=p.params)
    return {
        "status": "ok",
        "routes": [list(r) for r in normalise_routes(inst, raw.routes)],
        "objective": sol.objective,
        "optimal": bool(raw.optimal),
        "bound": finite_or_none(raw.bound),
        "runtime": sol.runtime_s,
        "trace": [[float(t), float(v)] for t, v in sol.trace],
    }


def _run_episode(inst: Instance, p: Payload) -> dict[str, Any]:
    from mrta_opt.bench.dynamic import run_episode

    return {"status": "ok", **run_episode(inst, p.solver, seed=p.seed, time_limit=p.time_limit, params=p.params)}
