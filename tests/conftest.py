import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def grid_coordinates(side: int) -> np.ndarray:
    """Cell-centre coordinates of an (side+2)^2 grid including boundary cells (unit domain)."""
    return (np.arange(side + 2) - 0.5) / side


@pytest.fixture(scope="session")
def cold_run(tmp_path_factory):
    """One cold `fluidsim run` of helpers.BASE with its state saved (test_cli's and test_report's)."""
    from .helpers import invoke, write_config

    tmp = tmp_path_factory.mktemp("cold")
    out = tmp / "out"
    result = invoke("run", write_config(tmp), "--out", out, "--save-state", "--no-progress")
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="session")
def worker_env():
    """Environment for subprocesses: the tests' numba cache, the repo importable."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


FAST = {
    "test_config.py": ("test_bad_input", "test_missing_file", "test_types_are", "test_a_config_that_is_not",
                       "test_threads_auto", "test_a_scene_an_algorithm_cannot", "test_the_density_spread",
                       "test_samets_search", "test_a_particle_count"),
    "test_memory.py": ("test_a_state_that_cannot_fit",),
    "test_cli.py": ("test_out_folder", "test_a_second_sweep"),
    "test_results.py": ("test_a_file_cut", "test_a_damaged_middle", "test_a_meta_json", "test_one_writer"),
    "test_sweep.py": ("test_a_sweep_is", "test_cases_merge", "test_set_wins", "test_the_essay_sweep",
                      "test_bad_sweep", "test_a_worker_with_other", "test_a_reference_of_the_other_kind"),
    "test_metrics.py": ("test_the_ghia", "test_every_reynolds", "test_a_run_is_matched", "test_the_doubtful",
                        "test_the_metric_is_zero", "test_martin_moyce", "test_reference_error"),
    "test_plugins.py": ("test_entry_points", "test_the_kernel_cache_tag", "test_a_dask_worker_without"),
    "test_compare.py": ("test_compare",),
    "test_defaults.py": ("test_every_essay_config_pins",),
}
"""`make test-fast`'s tier (pytest -m fast, under a minute): the contracts an edit most often
breaks (config and CLI errors, results files, sweep planning, the essay's pins), none of which
compiles a kernel. `make test` runs everything."""


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.name.startswith(FAST.get(item.path.name, ())):
            item.add_marker(pytest.mark.fast)
