"""The import graph of ``mrta_opt``: import circles and upward arrows between its layers.

Layers, bottom up (../shared/DESIGN.md, README): the model (instance, solution, evaluator, io,
fields, errors, limits, tolerances, distance, budget, generate, vrplib_import) -> routes -> solvers -> dynamic ->
bench -> commands and the CLI. Nothing low imports anything high.

An import is *module-level* when it runs as the module is imported (the module body, a class
body, an ``if``/``try`` at module level); ``if TYPE_CHECKING:`` imports never run and are not
counted; an import inside a function is *lazy* and reported on its own. ``from a import b``
counts as an arrow to ``a.b`` when that is a module, to ``a`` otherwise.

    python scripts/import_graph.py            # the report; exit 1 on a module-level circle or arrow
    python scripts/import_graph.py --lazy     # lazy imports too

``tests/test_import_graph.py`` holds the allow-list of what remains, each with its reason.
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

PACKAGE = "mrta_opt"
ROOT = Path(__file__).resolve().parent.parent

#: Layer of a module: the first prefix listed that it starts with (longest first).
LAYERS: dict[str, int] = {
    "mrta_opt.routes": 1,
    "mrta_opt.solvers": 2,
    "mrta_opt.dynamic": 3,
    "mrta_opt.bench": 4,
    "mrta_opt.commands": 5,
    "mrta_opt.cli": 5,
    "mrta_opt.__main__": 5,
}
LAYER_NAMES = ("model", "routes", "solvers", "dynamic", "bench", "commands/cli")


class Arrow(NamedTuple):
    source: str
    target: str
    line: int
    lazy: bool


def layer(module: str) -> int:
    for prefix in sorted(LAYERS, key=len, reverse=True):
        if module == prefix or module.startswith(prefix + "."):
            return LAYERS[prefix]
    return 0


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the package: dotted name -> file (a package is its ``__init__``)."""
    found = {}
    for path in sorted((root / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join(parts)] = path
    return found


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(node: ast.AST, lazy: bool) -> Iterator[tuple[ast.Import | ast.ImportFrom, bool]]:
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.Import, ast.ImportFrom)):
            yield child, lazy
        elif isinstance(child, ast.If) and _is_type_checking(child.test):
            for other in child.orelse:  # the `else:` of `if TYPE_CHECKING:` does run
                yield from _imports(ast.Module(body=[other], type_ignores=[]), lazy)
        elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            yield from _imports(child, True)
        else:
            yield from _imports(child, lazy)


def arrows(known: dict[str, Path]) -> list[Arrow]:
    """Every import of one ``mrta_opt`` module by another."""
    found = []
    for name, path in known.items():
        is_package = path.name == "__init__.py"
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for node, lazy in _imports(tree, False):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                base = node.module or ""
                if node.level:
                    here = name.split(".") if is_package else name.split(".")[:-1]
                    here = here[: len(here) - (node.level - 1)]
                    base = ".".join(here + ([base] if base else []))
                for alias in node.names:
                    sub = f"{base}.{alias.name}" if base else alias.name
                    targets.append(sub if sub in known else base)
            for target in targets:
                while target and target not in known:  # `import mrta_opt.x.y` of a name inside a module
                    target = target.rpartition(".")[0]
                arrow = Arrow(name, target, node.lineno, lazy)
                if target.startswith(PACKAGE) and target != name and arrow not in found:
                    found.append(arrow)
    return found


def upward(found: list[Arrow]) -> list[Arrow]:
    return [a for a in found if layer(a.target) > layer(a.source)]


def circles(found: list[Arrow]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    graph: dict[str, set[str]] = {}
    for a in found:
        graph.setdefault(a.source, set()).add(a.target)
        graph.setdefault(a.target, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    result: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                result.append(sorted(component))

    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(result)


def report(found: list[Arrow], title: str) -> list[str]:
    lines = [f"{title}:"]
    cycles = circles(found)
    lines.append(f"  circles: {len(cycles)}")
    lines += [f"    {' <-> '.join(c)}" for c in cycles]
    up = upward(found)
    lines.append(f"  upward arrows: {len(up)}")
    lines += [
        f"    {a.source} ({LAYER_NAMES[layer(a.source)]}) -> {a.target} ({LAYER_NAMES[layer(a.target)]})  line {a.line}"
        for a in sorted(up)
    ]
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lazy", action="store_true", help="report imports inside functions too")
    args = parser.parse_args(argv)
    found = arrows(modules())
    eager = [a for a in found if not a.lazy]
    lines = report(eager, "module-level imports")
    if args.lazy:
        lines += report(found, "module-level and lazy imports together")
    print("\n".join(lines))
    return 1 if circles(eager) or upward(eager) else 0


if __name__ == "__main__":
    raise SystemExit(main())
