"""The one entry-point loader (mrta_opt/plugins.py) behind the solver, policy and trainer registries."""

from __future__ import annotations

import importlib.metadata

import pytest

from mrta_opt import plugins
from mrta_opt.dynamic import registry as policy_registry
from mrta_opt.errors import InputError
from mrta_opt.solvers import registry as solver_registry


class _EP:
    def __init__(self, name: str, value: str) -> None:
        self.name, self.value = name, value


def test_entry_points_first_distribution_wins(monkeypatch):
    eps = [_EP("a", "pkg1:A"), _EP("b", "pkg1:B"), _EP("a", "pkg2:A")]
    monkeypatch.setattr(importlib.metadata, "entry_points", lambda group: eps if group == "g" else [])
    assert plugins.entry_points("g") == {"a": "pkg1:A", "b": "pkg1:B"}
    assert plugins.entry_points("other") == {}


def test_installed_groups_are_read():
    # this checkout is installed (pip install -e) with learned's entry points in pyproject.toml
    assert "three-layer" in plugins.entry_points(plugins.SOLVERS)
    assert "three-layer" in plugins.entry_points(plugins.POLICIES)
    assert "three-layer" in plugins.entry_points(plugins.TRAINERS)


def test_load_target():
    from mrta_opt.solvers.greedy import GreedySolver

    assert plugins.load_target("mrta_opt.solvers.greedy:GreedySolver") is GreedySolver
    assert plugins.load_target("mrta_opt.plugins:load.__name__") == "load"


@pytest.mark.parametrize(
    "target, why",
    [
        ("no_such_module_xyz:Thing", "No module named 'no_such_module_xyz'"),
        ("mrta_opt.plugins:NoSuchThing", "NoSuchThing"),
    ],
)
def test_load_failure_is_one_line(target, why):
    with pytest.raises(InputError) as info:
        plugins.load(target, kind="solver", name="x")
    assert info.value.field == "solver"
    assert info.value.problem.startswith("solver 'x' is not available here: ")
    assert why in info.value.problem and "\n" not in str(info.value)


def test_solver_target_naming_no_class_is_an_input_error(monkeypatch):
    # regression: a target whose module imports but lacks the attribute raised AttributeError
    monkeypatch.setitem(solver_registry.BUILTIN, "broken", "mrta_opt.solvers.greedy:NoSuchSolver")
    with pytest.raises(InputError, match="solver 'broken' is not available here: .*NoSuchSolver"):
        solver_registry.get("broken")
    assert (
        "broken",
        "(unavailable: mrta_opt.solvers.greedy:NoSuchSolver: module 'mrta_opt.solvers.greedy' "
        "has no attribute 'NoSuchSolver')",
    ) in solver_registry.describe()


def test_policy_target_naming_no_factory_is_an_input_error(monkeypatch):
    monkeypatch.setitem(policy_registry.BUILTIN, "broken", "mrta_opt.dynamic.policies:NoSuchPolicy")
    with pytest.raises(InputError, match="policy 'broken' is not available here: .*NoSuchPolicy"):
        policy_registry.make_policy("broken")


def test_unimportable_policy_plugin(monkeypatch):
    monkeypatch.setitem(policy_registry.BUILTIN, "gone", "no_such_module_xyz:Policy")
    with pytest.raises(InputError, match="policy 'gone' is not available here: No module named"):
        policy_registry.make_policy("gone")


def test_trainer_that_fails_to_import_is_one_line(monkeypatch, tmp_path):
    import argparse
    import importlib.util

    from mrta_opt.commands import train

    if importlib.util.find_spec("torch") is None:
        pytest.skip("mrta train refuses before any plugin is read without torch")
    cfg = tmp_path / "c.toml"
    cfg.write_text('method = "broken"\n', encoding="utf-8")
    real = plugins.entry_points
    monkeypatch.setattr(
        plugins,
        "entry_points",
        lambda group: {"broken": "no_such_module_xyz:cli_train"} if group == plugins.TRAINERS else real(group),
    )
    args = argparse.Namespace(config=str(cfg), out=str(tmp_path / "run"))
    with pytest.raises(InputError) as info:
        train.run(args)
    assert (info.value.field, info.value.problem) == (
        "train",
        "trainer 'broken' is not available here: No module named 'no_such_module_xyz'",
    )
