"""fluidsim.registry and fluidsim's own entry points: the four built-ins registered the way a
plugin's algorithms are, first and under names no plugin can take; the package list covers every
package; the one deprecated import path."""
from __future__ import annotations

import tomllib
import warnings

import pytest

from fluidsim import plugins, registry

from .conftest import ROOT

BUILT_IN = ("eulerian", "quadtree", "sph-brute", "sph-grid")


def test_the_built_ins_come_from_fluidsims_own_entry_points_first():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]
    assert tuple(project["fluidsim.algorithms"]) == BUILT_IN
    assert [ep.name for ep in plugins.entry_points("fluidsim.algorithms", own=True)] == list(BUILT_IN)
    assert tuple(registry.ALGORITHMS)[:4] == BUILT_IN  # whatever a plugin adds comes after
    own_scenes = [s.name for ep in plugins.entry_points("fluidsim.scenes", own=True) for s in ep.load()]
    assert own_scenes == list(registry.SCENES)[:len(own_scenes)] and "dam_break" in own_scenes
    for name in BUILT_IN:  # each spec is its home's, and names its own classes
        spec = registry.get(name)
        assert spec.params.__module__.startswith("fluidsim.algorithms.") and callable(spec.stages)
        assert spec.solver.startswith("fluidsim.algorithms.") and callable(spec.rules)


def test_no_plugin_takes_a_built_in_name_nor_registers_twice():
    import dataclasses

    with pytest.raises(ValueError, match="algorithm 'eulerian' is already registered"):
        registry.register(dataclasses.replace(registry.get("sph-grid"), name="eulerian"))
    with pytest.raises(ValueError, match="scene 'cavity' is already registered"):
        registry.register_scene(registry.SCENES["cavity"])
    with pytest.raises(TypeError, match="expected a fluidsim.registry.Scene"):
        registry.register_scene("cavity")
    assert registry.get("eulerian").family == "grid"


def test_every_package_is_in_pyprojects_package_list():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "fluidsim").rglob("__init__.py")}
    assert found <= listed, sorted(found - listed)


def test_the_old_import_path_of_the_spec_works_for_one_release_with_a_warning():
    import fluidsim.algorithms as old

    with pytest.warns(DeprecationWarning, match="fluidsim.registry.AlgorithmSpec"):
        spec_type = old.AlgorithmSpec
    assert spec_type is registry.AlgorithmSpec
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        from fluidsim.registry import AlgorithmSpec  # the new path warns nothing
    assert AlgorithmSpec is spec_type
    with pytest.raises(AttributeError):
        old.REGISTRY  # noqa: B018  (no other name survives the move)


def test_a_read_of_an_unknown_name_lists_what_is_registered():
    with pytest.raises(registry.UnknownAlgorithm, match="unknown algorithm 'nope'; registered: eulerian, quadtree"):
        registry.get("nope")
    assert registry.default_origin("eulerian", "linear_solver").startswith("measured: cavity 128^2")
    assert registry.default_origin("eulerian", "iterations") == "the essay's"
