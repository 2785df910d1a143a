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


def _fresh(script: str):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT,
                          env={**__import__("os").environ, "FLUIDSIM_PLUGINS": "0"})


def test_a_spec_registered_before_the_first_read_cannot_take_a_built_in_name():
    """A fresh process: a direct ``register`` is the registry's first touch; fluidsim's own are read
    in first, so the impostor is refused and the four stay whole."""
    done = _fresh("import dataclasses\nfrom fluidsim import registry\n"
                  "spec = registry.AlgorithmSpec('eulerian', 'grid', dict, frozenset(), 'x:Y', lambda p, r: [], "
                  "('n', 'O(n)', 1.0), 'an impostor', '#000000')\n"
                  "try:\n    registry.register(spec)\nexcept ValueError as exc:\n    print('refused:', exc)\n"
                  "print(list(registry.ALGORITHMS), registry.get('eulerian').title, len(registry.SCENES) > 5)\n")
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["refused: algorithm 'eulerian' is already registered; give it another name",
                                        "['eulerian', 'quadtree', 'sph-brute', 'sph-grid'] Eulerian (uniform grid) True"]


def test_when_fluidsims_own_fail_to_load_every_read_says_so_and_nothing_half_registered_stays():
    done = _fresh("from fluidsim import plugins, registry\n"
                  "def broken():\n    raise plugins.NotInstalled('not installed here')\n"
                  "plugins.load_own = broken\n"
                  "for _ in range(2):\n    try:\n        registry.get('eulerian')\n"
                  "    except plugins.NotInstalled as exc:\n        print('raised:', exc, len(registry._ALGORITHMS))\n")
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["raised: not installed here 0"] * 2


def test_an_unknown_scene_lists_the_registered_ones():
    assert registry.get_scene("cavity") is registry.SCENES["cavity"]
    with pytest.raises(registry.UnknownScene, match="unknown scene 'nope'; registered: random, plume, cavity"):
        registry.get_scene("nope")
