"""fluidsim.plugins: algorithms and scenes from entry points (fluidsim's own first), the kernel
cache tag over their kernels, and the worked example (examples/fluidsim-lbm) installed and swept
beside fluidsim's own."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from importlib.metadata import EntryPoint

import pandas as pd
import pytest

from fluidsim import plugins, registry
from fluidsim.registry import SCENES

from .conftest import ROOT

TOY = """
import dataclasses
from fluidsim import registry
from fluidsim.registry import SCENES, Scene

SPEC = dataclasses.replace(registry.get("eulerian"), name="toy-plugin", title="a plugin", kernels=("toy_kernels",))


def scenes():
    cavity = SCENES["cavity"]
    return [Scene("toy-cavity", "the cavity under another name", dict(cavity.variants))]

NOT_A_SPEC = 42

TAKEN = dataclasses.replace(SPEC, name="eulerian")
"""


@pytest.fixture
def toy_module(tmp_path, monkeypatch):
    (tmp_path / "toy_plugin.py").write_text(TOY)
    (tmp_path / "toy_kernels.py").write_text("# kernels a plugin names\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    loaded, failed = list(plugins.LOADED), list(plugins.FAILED)
    yield tmp_path
    if "toy-plugin" in registry.ALGORITHMS:
        registry.unregister("toy-plugin")
    if "toy-cavity" in SCENES:
        registry.unregister_scene("toy-cavity")
    plugins.LOADED[:], plugins.FAILED[:] = loaded, failed
    sys.modules.pop("toy_plugin", None)


def test_entry_points_register_an_algorithm_and_scenes_and_a_broken_one_is_named(toy_module, capsys):
    from fluidsim.config import validate

    done = plugins.load_entry_points("fluidsim.algorithms", [
        EntryPoint("toy", "toy_plugin:SPEC", "fluidsim.algorithms"),
        EntryPoint("missing", "no_such_module_here:SPEC", "fluidsim.algorithms"),
        EntryPoint("wrong", "toy_plugin:NOT_A_SPEC", "fluidsim.algorithms"),
        EntryPoint("taken", "toy_plugin:TAKEN", "fluidsim.algorithms"),
    ])
    done += plugins.load_entry_points("fluidsim.scenes", [EntryPoint("toy", "toy_plugin:scenes", "fluidsim.scenes")])
    assert [(p.group, p.added) for p in done] == [("fluidsim.algorithms", ("toy-plugin",)),
                                                   ("fluidsim.scenes", ("toy-cavity",))]
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3 and err == plugins.FAILED[-3:]
    assert "plugin 'missing' (fluidsim.algorithms = no_such_module_here:SPEC) was not loaded: ModuleNotFoundError" in err[0]
    assert "plugin 'wrong'" in err[1] and "expected a fluidsim.registry.AlgorithmSpec, got int" in err[1]
    assert "plugin 'taken'" in err[2] and "algorithm 'eulerian' is already registered" in err[2]
    assert registry.get("eulerian").solver == "fluidsim.algorithms.eulerian.solver:EulerianSolver"  # fluidsim's own kept
    config = validate({"name": "t", "algorithm": "toy-plugin", "scene": "toy-cavity", "n": 256, "solver": {"viscosity": 0.01}})
    assert config.scene_params_model() == SCENES["cavity"].params_model("eulerian")()
    assert "toy-plugin" in SCENES["toy-cavity"].algorithms() and registry.TITLES["toy-plugin"] == "a plugin"


def test_the_kernel_cache_tag_covers_a_plugins_kernel_modules(toy_module):
    """The runner's tag (computed where trials start) covers kernels/ and every registered home's
    kernel modules; a process the runner did not start keys its cache on the same tag."""
    from fluidsim.kernels import flags
    from fluidsim.runner.timing import cache_tag

    before = cache_tag()
    assert flags.default_cache_dir().name == before
    plugins.load_entry_points("fluidsim.algorithms", [EntryPoint("toy", "toy_plugin:SPEC", "fluidsim.algorithms")])
    assert toy_module / "toy_kernels.py" in flags.kernel_sources(registry.kernel_modules())
    registered = cache_tag()
    assert flags.default_cache_dir().name == registered
    (toy_module / "toy_kernels.py").write_text("# kernels a plugin names, changed\n")
    assert len({before, registered, cache_tag()}) == 3
    assert (ROOT / "fluidsim" / "kernels" / "boundaries.py") in flags.kernel_sources()


def test_a_dask_worker_without_a_plugin_is_named():
    from fluidsim.runner.executors import version_mismatch

    client = {"packages": {"numba": "0.60.0", "fluidsim_lbm": "0.1.0"}}
    lacking = {"packages": {"numba": "0.60.0", "fluidsim_lbm": None}}
    older = {"packages": {"numba": "0.60.0", "fluidsim_lbm": "0.0.9"}}
    assert version_mismatch({"client": client, "workers": {"tcp://a:1": client}}, ("fluidsim_lbm",)) == ""
    assert version_mismatch({"client": client, "workers": {"tcp://a:1": lacking}}, ("fluidsim_lbm",)) == \
        "worker tcp://a:1 cannot import plugin fluidsim_lbm (this client has 0.1.0)"
    assert version_mismatch({"client": client, "workers": {"tcp://a:1": older}}, ("fluidsim_lbm",)) == \
        "worker tcp://a:1 has fluidsim_lbm 0.0.9, this client 0.1.0"


SWEEP = """
name: plugin
algorithm: lbm
scene: cavity
n: 256
dt: 0.25
frames: 60
trials: 1
jit: cached
threads: 1
solver: {viscosity: 0.01}
sweep:
  algorithm: [eulerian, lbm]
  scene: [cavity, shear_wave]
  n: [256, 1024]
"""


@pytest.fixture(scope="module")
def lbm_site(tmp_path_factory):
    """examples/fluidsim-lbm built as a wheel and unpacked into a folder of its own (a separate
    install: the tests' environment stays without the plugin)."""
    where = tmp_path_factory.mktemp("lbm")
    shutil.copytree(ROOT / "examples" / "fluidsim-lbm", where / "source")  # the build's leftovers stay out of the clone
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(where / "wheel"),
                    str(where / "source")], check=True, capture_output=True)
    wheel, = (where / "wheel").glob("*.whl")
    zipfile.ZipFile(wheel).extractall(where / "site")
    return where


def _fluidsim(site, *args, cwd):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site / "site"), str(ROOT)])}
    return subprocess.run([sys.executable, "-m", "fluidsim", *args], cwd=cwd, env=env, capture_output=True, text=True)


@pytest.mark.slow
def test_the_example_lbm_plugin_is_installed_swept_reported_and_rendered(lbm_site, tmp_path):
    """The plugin's algorithm and scene reach scenes, sweep (each trial in a fresh process),
    report (alone, and beside the committed essay run of the four), run and render; its D2Q9 solver matches Ghia's Re = 100 cavity and the exact shear wave,
    converging at second order."""
    shown = _fluidsim(lbm_site, "scenes", cwd=tmp_path)
    assert shown.returncode == 0, shown.stderr
    assert "shear_wave: a decaying sine shear wave" in shown.stdout and "lbm frame: collide -> stream" in shown.stdout
    assert "magic = 0.1875 (fluidsim-lbm's" in shown.stdout
    assert "  fluidsim-lbm 0.1.0: lbm (fluidsim.algorithms = fluidsim_lbm:ALGORITHM)" in shown.stdout
    (tmp_path / "sweep.yaml").write_text(SWEEP)
    done = _fluidsim(lbm_site, "sweep", "sweep.yaml", "--out", "out", "--no-progress", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    reported = _fluidsim(lbm_site, "report", "out", cwd=tmp_path)
    assert reported.returncode == 0, reported.stderr
    frames = pd.read_csv(tmp_path / "out" / "frames.csv")
    runs = pd.read_csv(tmp_path / "out" / "runs.csv")
    assert set(runs["status"]) == {"ok"} and len(runs) == 8
    last = frames.sort_values("frame").groupby(["algorithm", "scene", "n"]).tail(1).set_index(["algorithm", "scene", "n"])
    assert last.loc[("lbm", "cavity", 1024), "ghia_rms"] < 0.01  # 32^2 at Re = 100 (measured 0.0054)
    wave = last.xs(("lbm", "shear_wave"), level=("algorithm", "scene"))["shear_l2_velocity"]
    assert wave[1024] < 0.01 and wave[256] / wave[1024] > 3.0  # second order: 16^2 -> 32^2 divides it by ~4
    assert (frames.loc[frames["algorithm"] == "lbm", "mass"] - 1.0).abs().max() < 1e-9  # bounce-back conserves mass
    report = (tmp_path / "out" / "report.md").read_text()
    assert "Lattice-Boltzmann D2Q9 (plugin)" in report and "| lbm | 1024 | shear_wave |" in report
    assert "shear_l2_velocity" in report
    # beside the essay's four: the committed essay run and this sweep in one report
    shutil.copytree(ROOT / "results" / "essay", tmp_path / "sets" / "essay")
    shutil.copytree(tmp_path / "out", tmp_path / "sets" / "plugin")
    both = _fluidsim(lbm_site, "report", "sets", "--out", "both", cwd=tmp_path)
    assert both.returncode == 0, both.stderr
    table = pd.read_csv(tmp_path / "both" / "table1.csv")
    assert set(table["algorithm"]) == {"eulerian", "quadtree", "sph-brute", "sph-grid", "lbm"}
    assert set(table.loc[table["algorithm"] == "lbm", "results"]) == {"plugin"}
    meta = json.loads((tmp_path / "out" / "meta.json").read_text())
    assert {(p["entry_point"], p["distribution"]) for p in meta["plugins"]} == {("lbm", "fluidsim-lbm"),
                                                                               ("shear_wave", "fluidsim-lbm")}
    (tmp_path / "one.yaml").write_text("name: one\nalgorithm: lbm\nscene: shear_wave\nn: 256\nframes: 2\n")
    ran = _fluidsim(lbm_site, "run", "one.yaml", "--out", "one", "--no-progress", cwd=tmp_path)
    assert ran.returncode == 0, ran.stderr
    assert set(pd.read_csv(tmp_path / "one" / "runs.csv")["status"]) == {"ok"}
    drawn = _fluidsim(lbm_site, "render", "one.yaml", "--frames", "0,2", "--out", "pictures", "--no-progress", cwd=tmp_path)
    assert drawn.returncode == 0, drawn.stderr
    assert (tmp_path / "pictures" / "frame_0002.png").stat().st_size > 0


@pytest.mark.slow
def test_a_script_that_imports_the_plugin_before_fluidsim_gets_it_registered(lbm_site, tmp_path):
    """``import fluidsim_lbm`` first starts fluidsim's import from inside the plugin's own. The
    registry reads the entry points on its first read, not at import, so the plugin's module is
    whole by then: nothing waits, and fluidsim's own are registered first."""
    script = ("import fluidsim_lbm\nfrom fluidsim import plugins, registry\nfrom fluidsim.config import validate\n"
              "unread = (len(registry._ALGORITHMS), hasattr(plugins, 'PENDING'))\n"
              "config = validate({'name': 'x', 'algorithm': 'lbm', 'scene': 'shear_wave', 'n': 256})\n"
              "print(unread, config.algorithm, list(registry.ALGORITHMS), [p.entry_point for p in plugins.LOADED], "
              "plugins.FAILED)\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(lbm_site / "site"), str(ROOT)])}
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    assert done.stdout.strip() == ("(0, False) lbm ['eulerian', 'quadtree', 'sph-brute', 'sph-grid', 'lbm'] "
                                   "['lbm', 'shear_wave'] []")


@pytest.mark.slow
def test_fluidsim_plugins_0_loads_none_and_their_names_are_refused_in_one_line(lbm_site, tmp_path):
    (tmp_path / "one.yaml").write_text("name: one\nalgorithm: lbm\nscene: cavity\nn: 256\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(lbm_site / "site"), str(ROOT)]), "FLUIDSIM_PLUGINS": "0"}
    done = subprocess.run([sys.executable, "-m", "fluidsim", "run", "one.yaml"], cwd=tmp_path, capture_output=True,
                          text=True, env=env)
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert "algorithm: 'lbm' is not a registered algorithm; choose one of eulerian, quadtree, sph-brute, sph-grid" \
        in done.stderr
    assert not (tmp_path / "results").exists()


def _example_kernels():
    """The example's kernels from its source (not installed: nothing is registered)."""
    import importlib

    sys.path.insert(0, str(ROOT / "examples" / "fluidsim-lbm"))
    try:
        return importlib.import_module("fluidsim_lbm.kernels")
    finally:
        sys.path.pop(0)


def test_the_example_collision_keeps_each_nodes_mass_and_momentum_and_streaming_the_boxs(two_threads):
    """TRT collision relaxes only the non-conserved moments: every node keeps its mass and
    momentum; streaming in a periodic box moves populations (total mass and momentum kept),
    halfway bounce-back in a closed box keeps the total mass; 2 threads give the serial bits."""
    import numpy as np

    k = _example_kernels()
    rng = np.random.default_rng(4)
    side = 12
    rho, u, v = rng.uniform(0.9, 1.1, (side, side)), rng.uniform(-0.05, 0.05, (side, side)), rng.uniform(-0.05, 0.05, (side, side))
    f = np.empty((9, side, side))
    k.equilibrium(rho, u, v, f)
    f *= rng.uniform(0.97, 1.03, f.shape)  # off equilibrium

    def moments(f):
        r, ux, uy = (np.empty((side, side)) for _ in range(3))
        k.moments(f, r, ux, uy)
        return r, r * ux, r * uy

    before = moments(f)
    collided = f.copy()
    k.collide.serial(collided, 1.4, 1.1)
    assert not np.allclose(collided, f)
    for a, b in zip(before, moments(collided)):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-14)
    threaded = f.copy()
    k.collide(threaded, 1.4, 1.1)
    assert np.array_equal(threaded, collided)
    for periodic, lid in ((True, 0.0), (False, 0.0), (False, 0.1)):
        g, h = np.empty_like(f), np.empty_like(f)
        k.stream.serial(collided, g, periodic, lid)
        k.stream(collided, h, periodic, lid)
        assert np.array_equal(g, h)
        assert abs(g.sum() - collided.sum()) < 1e-12  # mass: the lid's term adds +-6 w u in pairs that cancel
        if periodic:
            totals = [m.sum() for m in moments(g)], [m.sum() for m in moments(collided)]
            np.testing.assert_allclose(totals[0], totals[1], rtol=0, atol=1e-12)
