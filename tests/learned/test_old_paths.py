"""The module paths from before the zoo (issue 22) keep working: each old module re-exports every
public name of the module it moved to (the same objects), the entry points an older install's
metadata names still load, and the old ``python -m`` commands still run. Nothing in learned/
imports an old path (the shims are for importers outside it)."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

_THREE_LAYER = (
    "checkpoint",
    "config",
    "episodes",
    "evaluate",
    "features",
    "global_allocation",
    "individual_selection",
    "plugin",
    "policy",
    "sac",
    "selection_only",
    "sequencing",
    "train",
)
#: old module -> the module(s) it re-exports
OLD: dict[str, tuple[str, ...]] = {
    **{f"learned.{m}": (f"learned.three_layer.{m}",) for m in _THREE_LAYER},
    **{
        f"learned.sequence.{m}": (f"learned.three_layer.sequence.{m}",)
        for m in ("evaluate", "held_karp", "pointer", "train")
    },
    **{f"learned.{m}": (f"learned.kit.{m}",) for m in ("nets", "progress", "provenance")},
    "learned.baselines.flat_sac": ("learned.sac_flat.sac",),
    "learned.baselines.flat_train": ("learned.sac_flat.train",),
    "learned.baselines.plugin": ("learned.sac_flat.plugin", "learned.two_stage.plugin"),
}
OLD_PACKAGES = ("learned.sequence", "learned.baselines")

#: The learned entry points of pyproject.toml before the move (an install made then names them).
OLD_ENTRY_POINTS = (
    "learned.plugin:ThreeLayerSolver",
    "learned.plugin:ThreeLayerLSSolver",
    "learned.plugin:ThreeLayerDistanceSolver",
    "learned.baselines.plugin:SacFlatSolver",
    "learned.baselines.plugin:TwoStageSolver",
    "learned.plugin:dynamic_policy",
    "learned.plugin:dynamic_distance_policy",
    "learned.baselines.plugin:sac_flat_policy",
    "learned.baselines.plugin:two_stage_policy",
    "learned.train:cli_train",
    "learned.baselines.flat_train:cli_train",
    "learned.sequence.train:cli_train",
)


@pytest.mark.parametrize("old", sorted(OLD))
def test_an_old_module_re_exports_its_new_one(old):
    shim = importlib.import_module(old)
    for new in OLD[old]:
        mod = importlib.import_module(new)
        public = [n for n in vars(mod) if not n.startswith("_")]
        assert public and [n for n in public if getattr(shim, n, None) is not getattr(mod, n)] == []


def test_the_old_entry_points_load_the_new_objects():
    from mrta_opt.plugins import load_target

    for target in OLD_ENTRY_POINTS:
        name = target.partition(":")[2]
        assert any(
            load_target(target) is getattr(importlib.import_module(new), name, None)
            for new in OLD[target.partition(":")[0]]
        ), target


@pytest.mark.parametrize("module", ["learned.evaluate", "learned.sequence.evaluate", "learned.sequence.train"])
def test_the_old_commands_run(module):
    proc = subprocess.run(
        [sys.executable, "-m", module, "--help"], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert proc.returncode == 0 and "usage:" in proc.stdout, proc.stderr


def _imports(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            yield node.module
            yield from (f"{node.module}.{a.name}" for a in node.names)


def test_nothing_in_learned_imports_an_old_path():
    shims = {ROOT / (m.replace(".", "/") + ".py") for m in OLD}
    shims |= {ROOT / m.replace(".", "/") / "__init__.py" for m in OLD_PACKAGES}
    old = set(OLD) | set(OLD_PACKAGES)
    found = []
    for path in sorted((ROOT / "learned").rglob("*.py")):
        if path in shims:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        found += [f"{path.relative_to(ROOT)}: {name}" for name in _imports(tree) if name in old]
    assert found == []
    for path in shims:  # a shim holds its docstring and re-exports, nothing else
        assert path.is_file() and len(path.read_text(encoding="utf-8").splitlines()) <= 8, path
