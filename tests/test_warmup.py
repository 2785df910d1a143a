"""`fluidsim warmup`: a config's kernels compiled into the persistent cache that jit: cached loads,
so that a cached trial's first frame compiles nothing; one kernel set per distinct set of kernels;
bad input refused in one line."""
import subprocess
import sys

import yaml

from fluidsim.config import validate
from fluidsim.runner.run import execute_trial, kernel_sets

from .conftest import ROOT
from .helpers import invoke

CONFIG = {"name": "w", "algorithm": "eulerian", "scene": "random", "n": 64, "frames": 2, "trials": 1, "dt": 0.1,
          "seed": 1, "jit": "cached", "threads": 1}


def test_warmup_fills_the_cache_a_cached_trial_then_only_loads(tmp_path, monkeypatch, worker_env):
    cache_root = tmp_path / "cache"
    monkeypatch.setenv("FLUIDSIM_CACHE_DIR", str(cache_root))
    path = tmp_path / "w.yaml"
    path.write_text(yaml.safe_dump({**CONFIG, "sweep": {"n": [64, 256], "seed": [1, 2]}}))
    done = subprocess.run([sys.executable, "-m", "fluidsim", "warmup", str(path), "--no-progress"], cwd=ROOT,
                          env={**worker_env, "FLUIDSIM_CACHE_DIR": str(cache_root)}, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    assert "1 of 1 kernel set(s)" in done.stdout  # four points, one set of kernels (size and seed change none)
    assert list(cache_root.rglob("*.nbi")), "no numba index written"
    from fluidsim.runner.timing import persistent_cache_dir

    outcome = execute_trial(validate(CONFIG), 1, 1, persistent_cache_dir())
    frames = outcome.result["frames"]
    assert outcome.result["status"] == "ok" and frames[0]["compile_ns"] == 0 and frames[0]["jit_ns"] > 0


def test_kernel_sets_are_one_per_distinct_set_of_kernels():
    points = [validate({**CONFIG, "n": n, "seed": s}) for n in (64, 256) for s in (1, 2)]
    assert len(kernel_sets(points)) == 1
    other = validate({**CONFIG, "solver": {"dtype": "float64"}})
    off = validate({**CONFIG, "jit": "off", "algorithm": "sph-grid", "n": 100, "dt": 1e-4})
    assert len(kernel_sets([*points, other, off])) == 2  # float64 (the default float32's other) is a set of its own; off compiles nothing


def test_warmup_refuses_bad_input_in_one_line(tmp_path):
    path = tmp_path / "w.yaml"
    path.write_text(yaml.safe_dump({**CONFIG, "n": -4}))
    result = invoke("warmup", path, "--no-progress")
    assert result.exit_code == 2 and result.output.count("fluidsim: error:") == 1 and "n" in result.output


def test_the_priming_run_is_valid_for_every_algorithm_at_its_defaults():
    """prime_cache's tiny run must pass the rules the resolved config set: block leaves (the
    quadtree's default, block: auto -> 16 at 128^2) need 4 x 4 blocks, not the 4 x 4 cells
    that once made `fluidsim warmup` and every jit: cached quadtree trial fail."""
    from fluidsim.registry import ALGORITHMS, GRID_ALGORITHMS
    from fluidsim.runner.run import prime_config

    for name in ALGORITHMS:
        config = validate({**CONFIG, "algorithm": name, "n": 16384 if name in GRID_ALGORITHMS else 1024,
                           "dt": 0.001})
        tiny = prime_config(config)
        again = validate(tiny.model_dump(mode="json"))  # what the priming worker does
        assert again.n == tiny.n and again.frames == 1 and again.jit == "warm"
        if name == "quadtree":
            assert config.solver_params().block == 16 and again.n == (4 * 16) ** 2
    for block, level in ((1, 7), (16, 3), (1, 0)):  # configs/trade-quadtree.yaml's max_level: [6, 7]
        config = validate({**CONFIG, "algorithm": "quadtree", "n": 65536, "solver": {"block": block, "max_level": level}})
        again = validate(prime_config(config).model_dump(mode="json"))
        assert again.solver_params().max_level == level and again.n <= config.n


def test_a_failed_priming_is_said_on_stderr(monkeypatch, capsys, tmp_path):
    from fluidsim.runner import run

    class Failed:
        result = {"status": "error: trial process exited with code 1 (a reason)"}

    monkeypatch.setattr(run, "prime_cache", lambda *args, **kwargs: Failed())
    status = run._prime(validate(CONFIG), 1, tmp_path)
    err = capsys.readouterr().err
    assert status.startswith("error") and err.count("\n") == 1
    assert "fluidsim: warning: priming the kernel cache for w (eulerian) failed: error" in err and "a reason" in err


def test_every_kernel_set_of_every_shipped_config_primes_on_a_scene_its_rules_accept():
    """The priming run of each kernel set of configs/*.yaml (their sweeps and references) passes
    validation again, as the priming worker validates it: a refused one leaves its jit: cached
    trials compiling in their frames."""
    from fluidsim import api
    from fluidsim.runner.run import prime_config

    sets = 0
    for path in sorted((ROOT / "configs").glob("*.yaml")):
        points, references, _ = api.plan(path)
        for config in kernel_sets(list(points) + list(references.values())):
            validate(prime_config(config).model_dump(mode="json"))
            sets += 1
    assert sets > 100
