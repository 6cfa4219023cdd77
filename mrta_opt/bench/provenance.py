"""Where a stored run came from: the code that made it and, for a learned solver, the
checkpoint it loaded.

Code identity (:func:`code_version`): in a git checkout, the commit, a dirty flag and the
git tree hashes of the code folders (``mrta_opt`` and ``learned``, plus the uncommitted
changes to them when dirty), so a commit that only touches README, tests or reports does not
make every stored row "other code"; outside git, the installed package version. Git runs
with the package's folder as its working directory and a short timeout; a missing git, a
folder outside a repository or a slow git fall back to the package version, never to an
error.

Solver identity (:func:`solver_provenance`): a solver may define ``provenance(params) ->
dict`` (``checkpoint``, ``checkpoint_sha256``); a solver without it whose params have a
``checkpoint`` field gets the same from the file it will load (``params.checkpoint``, else
the solver's ``default_checkpoint`` or its module's ``DEFAULT_CHECKPOINT``/``CHECKPOINT``).
Nothing here imports torch.
"""

from __future__ import annotations

import hashlib
import subprocess
from dataclasses import fields, is_dataclass
from functools import lru_cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any, Mapping

#: Folders, relative to the repository root, whose content is "the code" of a run.
CODE_FOLDERS = ("mrta_opt", "learned")
GIT_TIMEOUT_S = 5.0
PACKAGE = "mrta-opt"


def _git(args: list[str], cwd: Path) -> str | None:
    try:
        out = subprocess.run(["git", *args], cwd=cwd, capture_output=True, timeout=GIT_TIMEOUT_S, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.decode("utf-8", "replace") if out.returncode == 0 else None


def package_version() -> str | None:
    try:
        return version(PACKAGE)
    except PackageNotFoundError:
        return None


@lru_cache(maxsize=4)
def code_version(package_dir: str | None = None) -> dict[str, Any]:
    """``{"commit", "dirty", "tree", "version"}`` of the code in ``package_dir`` (default: this
    package's folder). ``tree`` is the identity runs are compared by: the code folders' git
    trees (and a hash of their uncommitted changes), or ``"mrta-opt VERSION"`` without git."""
    pkg = Path(package_dir) if package_dir else Path(__file__).resolve().parents[1]
    ver = package_version()
    fallback = {"commit": None, "dirty": None, "tree": f"{PACKAGE} {ver or 'unknown'}", "version": ver}
    top = _git(["rev-parse", "--show-toplevel"], pkg)
    commit = _git(["rev-parse", "HEAD"], pkg)
    if not top or not commit:
        return fallback
    root = Path(top.strip())
    folders = [f for f in CODE_FOLDERS if (root / f).is_dir()]
    trees = []
    for f in folders:
        t = _git(["rev-parse", f"HEAD:{f}"], root)
        trees.append(f"{f}={t.strip() if t else 'untracked'}")
    status = _git(["status", "--porcelain", "--", *folders], root)
    if status is None:
        return fallback
    dirty = bool(status.strip())
    ident = ";".join(trees)
    if dirty:  # the uncommitted changes are part of the code: hash the diff and untracked files
        h = hashlib.sha256((_git(["diff", "HEAD", "--", *folders], root) or "").encode())
        for name in sorted(
            (_git(["ls-files", "--others", "--exclude-standard", "--", *folders], root) or "").splitlines()
        ):
            h.update(name.encode())
            h.update(file_sha256(root / name).encode())
        ident += f";changes={h.hexdigest()[:16]}"
    return {
        "commit": commit.strip(),
        "dirty": dirty,
        "tree": hashlib.sha256(ident.encode()).hexdigest()[:16],
        "version": ver,
    }


def short(commit: str | None) -> str:
    return commit[:10] if commit else "unknown"


def describe(commit: str | None, dirty: Any, tree: str | None = None) -> str:
    """``abc1234567``, ``abc1234567+changes`` or the package version when there was no git."""
    if commit:
        return short(commit) + ("+changes" if dirty else "")
    return tree or "unknown (made before code versions were recorded)"


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return "unreadable"
    return h.hexdigest()


@lru_cache(maxsize=64)
def _file_sha256_cached(path: str, mtime_ns: int, size: int) -> str:
    return file_sha256(path)


def checkpoint_provenance(path: str | Path | None) -> dict[str, Any]:
    """``{"checkpoint": path, "checkpoint_sha256": hex}`` of the file a solver loads (sha256
    None when the file is missing: the solver will refuse or fail, and say so)."""
    if not path:
        return {}
    p = Path(path)
    try:
        st = p.resolve().stat()
    except OSError:
        return {"checkpoint": str(p), "checkpoint_sha256": None}
    return {
        "checkpoint": str(p),
        "checkpoint_sha256": _file_sha256_cached(str(p.resolve()), st.st_mtime_ns, st.st_size),
    }


def _default_checkpoint(solver: Any) -> Any:
    import sys

    for attr in ("default_checkpoint",):
        if getattr(solver, attr, None):
            return getattr(solver, attr)
    module = sys.modules.get(type(solver).__module__)
    for attr in ("DEFAULT_CHECKPOINT", "CHECKPOINT"):
        if module is not None and getattr(module, attr, None):
            return getattr(module, attr)
    return None


def solver_provenance(solver: Any, params: Mapping[str, Any] | None) -> dict[str, Any]:
    """What identifies ``solver`` with ``params`` beyond the code: the checkpoint it loads.
    ``{}`` for a solver without one; never raises (a broken hook records its error)."""
    from mrta_opt.solvers import registry
    from mrta_opt.solvers.base import make_params

    try:
        obj = registry.get(solver) if isinstance(solver, str) else solver
    except Exception:  # a dynamic policy, or a solver not loadable here: nothing to read
        return {}
    ptype = getattr(obj, "params_type", None)
    try:
        p = make_params(ptype, dict(params or {})) if ptype is not None else None
    except Exception:
        p = None
    hook = getattr(obj, "provenance", None)
    if callable(hook):
        try:
            out = hook(p)
            return dict(out) if isinstance(out, Mapping) else {}
        except Exception as exc:
            return {"provenance_error": f"{type(exc).__name__}: {exc}"[:300]}
    if p is None or not (is_dataclass(p) and any(f.name == "checkpoint" for f in fields(p))):
        return {}
    return checkpoint_provenance(getattr(p, "checkpoint", "") or _default_checkpoint(obj))
