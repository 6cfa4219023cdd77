"""The import graph of mrta_opt (scripts/import_graph.py): no module-level import circle and no
upward arrow between the layers (model -> routes -> solvers -> dynamic -> bench -> commands/cli),
lazy imports included, bar the allow-lists below, each with its reason."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("import_graph", ROOT / "scripts" / "import_graph.py")
assert _spec is not None and _spec.loader is not None
graph = importlib.util.module_from_spec(_spec)
sys.modules["import_graph"] = graph
_spec.loader.exec_module(graph)

#: (importer, imported) -> why it stays. Module-level imports.
ALLOWED_UPWARD: dict[tuple[str, str], str] = {}
#: Lazy imports (inside a function) that point upward.
ALLOWED_LAZY_UPWARD: dict[tuple[str, str], str] = {}
#: Import circles (each a sorted tuple of module names), module-level or lazy.
ALLOWED_CIRCLES: dict[tuple[str, ...], str] = {}


@pytest.fixture(scope="module")
def arrows():
    return graph.arrows(graph.modules(ROOT))


def test_no_new_module_level_circle(arrows):
    eager = [a for a in arrows if not a.lazy]
    assert {tuple(c) for c in graph.circles(eager)} <= set(ALLOWED_CIRCLES)


def test_no_new_circle_with_lazy_imports(arrows):
    assert {tuple(c) for c in graph.circles(arrows)} <= set(ALLOWED_CIRCLES)


def test_no_new_upward_arrow(arrows):
    eager = {(a.source, a.target) for a in graph.upward(arrows) if not a.lazy}
    lazy = {(a.source, a.target) for a in graph.upward(arrows) if a.lazy} - eager
    assert eager <= set(ALLOWED_UPWARD), sorted(eager - set(ALLOWED_UPWARD))
    assert lazy <= set(ALLOWED_LAZY_UPWARD), sorted(lazy - set(ALLOWED_LAZY_UPWARD))


def test_allow_lists_hold_only_what_remains(arrows):
    # an entry fixed is taken off, so the list says what is left
    up = {(a.source, a.target) for a in graph.upward(arrows)}
    assert set(ALLOWED_UPWARD) | set(ALLOWED_LAZY_UPWARD) <= up
    assert set(ALLOWED_CIRCLES) <= {tuple(c) for c in graph.circles(arrows)}


def test_record_and_replay_are_apart(arrows):
    # regression: dynamic.record imported the simulator (in replay()), which imports record
    assert not any(a.source == "mrta_opt.dynamic.record" and a.target == "mrta_opt.dynamic.simulator" for a in arrows)


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


def test_the_checker_finds_circles_and_upward_arrows(tmp_path):
    _write(
        tmp_path,
        {
            "mrta_opt/__init__.py": "",
            "mrta_opt/instance.py": "from mrta_opt.bench import store\n",  # upward, module level
            "mrta_opt/evaluator.py": "def f():\n    from mrta_opt.solvers import base\n",  # upward, lazy
            "mrta_opt/bench/__init__.py": "",
            "mrta_opt/bench/store.py": "from . import record\n",  # relative
            "mrta_opt/bench/record.py": "import mrta_opt.bench.store\n",  # circle store <-> record
            "mrta_opt/solvers/__init__.py": "",
            "mrta_opt/solvers/base.py": (
                "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from mrta_opt.commands import x\n"
            ),  # never runs: not counted
            "mrta_opt/commands/__init__.py": "",
            "mrta_opt/commands/x.py": "from mrta_opt.instance import *\n",
        },
    )
    found = graph.arrows(graph.modules(tmp_path))
    eager = [a for a in found if not a.lazy]
    assert graph.circles(eager) == [["mrta_opt.bench.record", "mrta_opt.bench.store"]]
    assert {(a.source, a.target, a.lazy) for a in graph.upward(found)} == {
        ("mrta_opt.instance", "mrta_opt.bench.store", False),
        ("mrta_opt.evaluator", "mrta_opt.solvers.base", True),
    }
    assert not any(a.source == "mrta_opt.solvers.base" for a in found)
