"""fluidsim.config: loading, validation and one-line refusals of bad input (through the CLI where that is the contract), threads."""
import pytest

from fluidsim.config import load_config, validate
from fluidsim.strict import ConfigError

from .helpers import BASE, invoke, scene_config, write_config

# -- bad input: exit 2, one clear line naming the field, nothing written --------------------
BAD = {
    "malformed yaml": ("name: x\nalgorithm: [eulerian\n", "not valid YAML"),
    "top level list": ("- 1\n- 2\n", "top level must be a mapping"),
    "unknown key": (None, {"colour": "blue"}, "colour: unknown key"),
    "unknown solver key": (None, {"solver": {"iteratons": 5}}, "solver.iteratons: unknown key"),
    "negative size": (None, {"n": -1024}, "n: input should be greater than 0"),
    "non-square grid size": (None, {"n": 1000}, "n: 1000 is not a square number"),
    "infinite dt": (None, {"dt": float("inf")}, "dt: input should be a finite number"),
    "nan dt": (None, {"dt": float("nan")}, "dt: input should be a finite number"),
    "negative dt": (None, {"dt": -0.1}, "dt: input should be greater than 0"),
    "text size": (None, {"n": "big"}, "n: input should be a valid integer"),
    "unknown algorithm": (None, {"algorithm": "lbm"}, "algorithm: 'lbm' is not a registered algorithm; choose one of "
                                                      "eulerian, quadtree, sph-brute, sph-grid"),
    "unknown scene": (None, {"scene": "ocean"}, "scene: 'ocean' is not a registered scene; choose one of random"),
    "bad dtype": (None, {"solver": {"dtype": "float16"}}, "solver.dtype: input should be"),
    "zero iterations": (None, {"solver": {"iterations": 0}}, "solver.iterations: input should be greater than or equal to 1"),
    "negative viscosity": (None, {"solver": {"viscosity": -1.0}}, "solver.viscosity"),
    "reversed range": (None, {"scene_params": {"density": [5, 1]}}, "scene_params: density: low 5.0 is above high 1.0"),
    "bad jit mode": (None, {"jit": "hot"}, "jit: input should be"),
    "sweep in run": (None, {"sweep": {"n": [1024, 4096]}}, "sweep:"),
    # strict configs (issue 29): a key written twice, booleans and numbers kept apart, knobs bounded
    "key written twice": ("name: x\nalgorithm: eulerian\nn: 1024\nframes: 2\nn: 4096\n",
                          "line 5: key 'n' is written twice (first at line 3); keep one"),
    "solver key twice": ("name: x\nalgorithm: eulerian\nn: 1024\nsolver:\n  iterations: 5\n  dtype: float64\n"
                         "  iterations: 20\n", "line 7: key 'iterations' is written twice (first at line 5)"),
    "boolean size": (None, {"n": True}, "n: true is a boolean where a number belongs"),
    "boolean dt": (None, {"dt": False}, "dt: false is a boolean where a number belongs"),
    "boolean sweeps": (None, {"solver": {"iterations": True}}, "solver.iterations: true is a boolean where a number"),
    "boolean in a range": (None, {"scene_params": {"density": [0.0, True]}}, "scene_params.density: true is a boolean"),
    "number for a boolean": (None, {"flush_subnormals": 1}, "flush_subnormals: 1 is not a boolean; write true or false"),
    "text for a boolean": (None, {"solver": {"warm_start": "yes"}}, "solver.warm_start: 'yes' is not a boolean"),
    "max_level past the finest": (None, {"algorithm": "quadtree", "solver": {"max_level": 60, "block": 1}},
                                  "solver.max_level: 60 is deeper than a 16^2 tree goes (its one-cell leaves are at "
                                  "level 4); use 0-4"),
    "zero tolerance": (None, {"algorithm": "quadtree", "solver": {"velocity_tolerance": 0.0}},
                       "solver.velocity_tolerance: input should be greater than 0"),
    "text tolerance": (None, {"algorithm": "quadtree", "solver": {"velocity_tolerance": "loose"}},
                       "solver.velocity_tolerance: input should be a valid number, unable to parse string as a "
                       "number, or 'auto' (got 'loose')"),
    "zero compile workers": (None, {"compile_workers": 0},
                             "compile_workers: input should be greater than or equal to 1, or 'auto' (got 0)"),
    "tolerance of one": (None, {"algorithm": "quadtree", "solver": {"density_tolerance": 1.0}},
                         "solver.density_tolerance: input should be less than 1"),
    "zero cycles": (None, {"solver": {"cycles": 0}}, "solver.cycles: input should be greater than or equal to 1"),
}


# -- input and results a user can damage (issue 17) -----------------------------------------
RAW = {
    "binary bytes": (b"\x00\x01\xff\xfe name: x\n", "not UTF-8 text"),
    "nul bytes": (b"name: x\x00\nalgorithm: eulerian\n", "NUL bytes"),
    "a megabyte": (b"# " + b"x" * (1 << 20) + b"\n", "is not a config"),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_input_exits_2_with_one_line_and_writes_nothing(case, tmp_path):
    spec = BAD[case]
    if spec[0] is not None:
        path, expected = tmp_path / "config.yaml", spec[1]
        path.write_text(spec[0])
    else:
        path, expected = write_config(tmp_path, **spec[1]), spec[2]
    out = tmp_path / "out"
    result = invoke("run", path, "--out", out, "--no-progress")
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], result.stderr
    assert "Traceback" not in result.output
    assert not out.exists()


def test_missing_file_and_malformed_set_are_one_line_errors(tmp_path):
    result = invoke("run", tmp_path / "nope.yaml", "--no-progress")
    assert result.exit_code == 2 and "config file not found" in result.stderr and len(result.stderr.splitlines()) == 1
    result = invoke("run", write_config(tmp_path), "--set", "n", "--no-progress")
    assert result.exit_code == 2 and "--set: expected key=value" in result.stderr


def test_types_are_normalised_once_and_overrides_win(tmp_path):
    config = load_config(write_config(tmp_path, dt=1), ["n=1024", "solver.iterations=20", "solver.viscosity=1e-3"])
    assert isinstance(config.dt, float) and config.dt == 1.0
    assert config.n == 1024 and config.solver["iterations"] == 20 and config.solver["viscosity"] == 0.001
    assert config.solver["ordering"] == "red-black"  # defaults filled in and recorded
    with pytest.raises(ConfigError, match="n: 1000"):
        validate({**BASE, "n": 1000})


def test_a_particle_count_is_not_held_to_squares_but_a_grid_is(tmp_path):
    assert validate({**BASE, "algorithm": "sph-grid", "n": 1000, "solver": {}}).n == 1000
    with pytest.raises(ConfigError, match="not a square number"):
        validate({**BASE, "n": 1000})
    with pytest.raises(ConfigError, match="scene 'dam_break' cannot run on 'eulerian': it needs free surface, gravity, which eulerian does not model"):
        validate({**BASE, "scene": "dam_break"})


@pytest.mark.parametrize("case", list(RAW), ids=list(RAW))
def test_a_config_that_is_not_a_small_text_file_exits_2_with_one_line(case, tmp_path):
    raw, expected = RAW[case]
    path = tmp_path / "config.yaml"
    path.write_bytes(raw)
    for command in (["run", path, "--out", tmp_path / "out"], ["sweep", path, "--out", tmp_path / "out"]):
        result = invoke(*command, "--no-progress")
        assert result.exit_code == 2, result.output
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and expected in lines[0], result.stderr
        assert "Traceback" not in result.output and not (tmp_path / "out").exists()


def test_a_cpu_is_named_with_its_family_model_and_stepping():
    """Two generations a VM names alike ("AMD EPYC") are told apart; the first processor is read."""
    from fluidsim.cpus import model_from_cpuinfo

    zen3 = "processor\t: 0\ncpu family\t: 25\nmodel\t\t: 1\nmodel name\t: AMD EPYC\nstepping\t: 1\n\n"
    zen2 = zen3.replace("25", "23").replace("model\t\t: 1", "model\t\t: 49")
    assert model_from_cpuinfo(zen3) == "AMD EPYC (cpu family 25, model 1, stepping 1)"
    assert model_from_cpuinfo(zen2) == "AMD EPYC (cpu family 23, model 49, stepping 1)"
    assert model_from_cpuinfo(zen3 + zen2.replace("AMD EPYC", "other")) == model_from_cpuinfo(zen3)
    assert model_from_cpuinfo("processor\t: 0\nmodel name\t: Apple M2\n") == "Apple M2"  # no ids: the name
    assert model_from_cpuinfo("processor\t: 0\nBogoMIPS\t: 50\n") is None


def test_threads_auto_counts_the_cpus_this_process_may_use(tmp_path, monkeypatch):
    """The affinity mask, capped by a cgroup quota (v2's cpu.max), shared among trials at once."""
    import os

    from fluidsim import cpus

    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3}, raising=False)
    assert cpus.usable_cpus(tmp_path) == (4, "4 CPU(s) in this process's affinity mask")
    (tmp_path / "cpu.max").write_text("150000 100000\n")
    count, why = cpus.usable_cpus(tmp_path)
    assert count == 2 and "quota of 1.5" in why
    (tmp_path / "cpu.max").write_text("max 100000\n")
    assert cpus.usable_cpus(tmp_path)[0] == 4
    monkeypatch.setattr(cpus, "usable_cpus", lambda root=None: (4, "4 CPU(s)"))
    assert cpus.resolve_threads("auto", slots=2) == (2, "auto: 4 CPU(s), shared by 2 trials at once")
    assert cpus.resolve_threads(3) == (3, "set in the config")
    assert validate({**BASE}).threads == "auto"
    with pytest.raises(ConfigError, match="threads: expected a number of threads"):
        validate({**BASE, "threads": "many"})


def test_the_density_spread_criterion_is_refused_where_there_is_no_density():
    with pytest.raises(ConfigError, match="solver.criterion: spread adapts to the density, which scene 'cavity'"):
        validate({"name": "s", "algorithm": "quadtree", "scene": "cavity", "n": 256, "solver": {"criterion": "spread"}})


def test_a_scene_an_algorithm_cannot_run_is_refused_in_one_line():
    for scene, algorithm, needs in (("dam_break", "eulerian", "free surface"), ("cavity", "sph-grid", "lid"),
                                    ("plume", "sph-brute", "sources")):
        with pytest.raises(ConfigError) as info:
            scene_config(algorithm, scene)
        message = str(info.value)
        assert f"scene {scene!r} cannot run on {algorithm!r}" in message and needs in message and "\n" not in message


def test_samets_search_is_refused_in_the_periodic_box():
    with pytest.raises(ConfigError, match="solver.lookup: tree .* does not wrap round a periodic box"):
        validate({"name": "tg", "algorithm": "quadtree", "scene": "taylor_green", "n": 1024,
                  "solver": {"lookup": "tree"}})


def test_merge_keys_and_jit_off_stay_allowed(tmp_path):
    """YAML merge keys (`<<: *base`) are no key written twice, and a key beside a merge overrides
    the merged one; a bare `jit: off` (YAML 1.1's false) still means the JIT mode off."""
    path = tmp_path / "merge.yaml"
    path.write_text("name: m\nalgorithm: eulerian\nn: 1024\njit: off\nsolver: &s\n  iterations: 7\n"
                    "sweep:\n  cases:\n    - solver:\n        <<: *s\n        iterations: 9\n")
    from fluidsim.runner.plan import expand
    from fluidsim.config import read_yaml

    points = expand(read_yaml(path))
    assert [p.solver["iterations"] for p in points] == [9] and points[0].jit == "off"


def test_a_key_set_twice_on_the_command_line_is_refused(tmp_path):
    """--set takes each key once (refusal, not last-wins, as --help says), a key inside one
    already set included: either order would silently undo the other."""
    config = write_config(tmp_path)
    for pair in (("n=1024", "n=4096"), ("solver={iterations: 5}", "solver.iterations=20"),
                 ("solver.iterations=20", "solver={iterations: 5}")):
        result = invoke("run", config, "--set", pair[0], "--set", pair[1], "--out", tmp_path / "o", "--no-progress")
        assert result.exit_code == 2 and len(result.stderr.strip().splitlines()) == 1, result.stderr
        assert f"is set by both --set {pair[0]} and --set {pair[1]}; keep one" in result.stderr
    assert not (tmp_path / "o").exists()
    assert "each key once" in invoke("run", "--help").output


def test_a_sweep_with_refused_points_runs_nothing_and_names_each(tmp_path):
    config = write_config(tmp_path, sweep={"n": [256, 1000, 4096, 999], "solver.iterations": [10, True]})
    result = invoke("sweep", config, "--out", tmp_path / "o", "--no-progress")
    assert result.exit_code == 2 and not (tmp_path / "o").exists()
    lines = result.stderr.strip().splitlines()
    assert lines[0].startswith("fluidsim: error: ") and lines[0].endswith(": sweep: 6 of 8 points refused, so nothing ran:")
    assert len(lines) == 7 and all(line.startswith("fluidsim: error: sweep point ") for line in lines[1:]), lines
    assert sum("is not a square number" in line for line in lines) == 2  # 1000 and 999, with 10 sweeps
    assert sum("solver.iterations: true is a boolean" in line for line in lines) == 4
