import os
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def _numba_state():
    """(threads, flushing, cache folder) of this process, each None where nothing can have changed
    it yet, so that reading it starts nothing: numba's thread count before its thread pool exists
    (reading it would start one), the flush before fpmode's kernel was compiled (reading it would
    compile one), the cache folder before fluidsim's kernels were imported (that import points it
    at default_cache_dir() once, by design). The fast tier then starts and compiles nothing."""
    if "numba" not in sys.modules:
        return None, None, None
    import numba
    from numba.np.ufunc import parallel

    threads = numba.get_num_threads() if parallel._is_initialized else None
    fpmode = sys.modules.get("fluidsim.kernels.fpmode")
    flush = fpmode.flushing() if fpmode is not None and fpmode.mxcsr_update.signatures else None
    cache_dir = numba.config.CACHE_DIR if "fluidsim.kernels._jit" in sys.modules else None
    return threads, flush, cache_dir


def _environment():
    """os.environ, less pytest's own PYTEST_CURRENT_TEST (which names the test running)."""
    return {k: v for k, v in os.environ.items() if k != "PYTEST_CURRENT_TEST"}


@pytest.fixture(autouse=True)
def process_state_restored():
    """Every test leaves the process as it found it: numba's thread count, this thread's FTZ/DAZ
    bits, the environment and numba's cache folder. A test (or ``run_trial``) that changed one
    would change every later test: the 2-thread tests once ran on one thread because an earlier
    file had called ``numba.set_num_threads(1)``. A test that leaves one changed fails, and the
    state is put back for the next. (Worker threads' FTZ/DAZ bits are not read: that takes a
    parallel kernel; ``fpmode.set_flush`` sets and clears them all together.)"""
    environ = _environment()
    before = _numba_state()
    yield
    after = _numba_state()
    leaked = []
    threads, flush, cache_dir = before
    if after[0] is not None:
        import numba

        threads = numba.config.NUMBA_NUM_THREADS if threads is None else threads  # the pool starts with all
        if after[0] != threads:
            leaked.append(f"numba threads {threads} -> {after[0]}")
            numba.set_num_threads(threads)
    if after[1] is not None and after[1] != bool(flush):  # before fpmode compiled, nothing flushed
        leaked.append(f"flush subnormals {bool(flush)} -> {after[1]}")
        sys.modules["fluidsim.kernels.fpmode"].set_flush(bool(flush))
    if cache_dir is not None and after[2] != cache_dir:
        import numba

        leaked.append(f"numba cache folder {cache_dir} -> {after[2]}")
        numba.config.CACHE_DIR = cache_dir
    now = _environment()
    if now != environ:
        changed = {k for k in set(now) | set(environ) if now.get(k) != environ.get(k)}
        leaked.append(f"environment variables {sorted(changed)}")
        for key in changed:
            if key in environ:
                os.environ[key] = environ[key]
            else:
                del os.environ[key]
    assert not leaked, "the test left process state changed: " + "; ".join(leaked)


TWO_THREADS = 2


@pytest.fixture
def two_threads():
    """Run the test on 2 real numba threads, or skip it, saying why, where numba has fewer (a
    1-core machine or NUMBA_NUM_THREADS=1); the count found is put back after the test."""
    import numba

    if numba.config.NUMBA_NUM_THREADS < TWO_THREADS:
        pytest.skip(f"needs {TWO_THREADS} numba threads; this process has {numba.config.NUMBA_NUM_THREADS}")
    found = numba.get_num_threads()
    numba.set_num_threads(TWO_THREADS)
    assert numba.get_num_threads() == TWO_THREADS
    yield TWO_THREADS
    assert numba.get_num_threads() == TWO_THREADS, "the test changed the thread count it claims to run on"
    numba.set_num_threads(found)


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
                       "test_samets_search", "test_a_particle_count", "test_merge_keys", "test_a_key_set_twice",
                       "test_a_sweep_with_refused"),
    "test_memory.py": ("test_a_state_that_cannot_fit",),
    "test_cli.py": ("test_out_folder", "test_a_second_sweep"),
    "test_results.py": ("test_a_file_cut", "test_a_damaged_middle", "test_a_meta_json", "test_one_writer"),
    "test_sweep.py": ("test_a_sweep_is", "test_cases_merge", "test_set_wins", "test_the_essay_sweep",
                      "test_bad_sweep", "test_a_worker_with_other", "test_a_reference_of_the_other_kind",
                      "test_a_reference_list_needs"),
    "test_metrics.py": ("test_the_ghia", "test_every_reynolds", "test_a_run_is_matched", "test_the_doubtful",
                        "test_the_metric_is_zero", "test_martin_moyce", "test_reference_error"),
    "test_plugins.py": ("test_entry_points", "test_the_kernel_cache_tag", "test_a_dask_worker_without"),
    "test_compare.py": ("test_compare",),
    "test_imports.py": ("test_",),
    "test_registry.py": ("test_",),
    "test_defaults.py": ("test_every_essay_config_pins",),
}
"""`make test-fast`'s tier (pytest -m fast, under a minute): the contracts an edit most often
breaks (config and CLI errors, results files, sweep planning, the essay's pins), none of which
compiles a kernel. `make test` runs everything."""


SHARED = {"cold_run": "cold-run", "swept": "report-sweep", "lbm_site": "lbm-plugin", "cavity_errors": "cavity-128"}
"""Fixtures computed once per process (session or module scope, seconds to a minute each): under
`make test`'s xdist workers (one per core) (--dist loadgroup) every test that reads one runs in one group,
so the fixture is computed once, not once per worker."""


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.name.startswith(FAST.get(item.path.name, ())):
            item.add_marker(pytest.mark.fast)
        shared = [SHARED[name] for name in getattr(item, "fixturenames", ()) if name in SHARED]
        if shared and not item.get_closest_marker("xdist_group"):
            item.add_marker(pytest.mark.xdist_group(shared[0]))


def pytest_configure(config):
    """`schedule: auto` keeps its wisdom, and cold trials their kernel lists, beside the numba
    cache root: the tests keep theirs in a folder of their own (one per test session, which its
    xdist workers inherit), so that no test reads what another machine's or another session's
    probe chose, and none writes into the user's cache."""
    import tempfile

    if "FLUIDSIM_WISDOM" not in os.environ:
        os.environ["FLUIDSIM_WISDOM"] = str(Path(tempfile.mkdtemp(prefix="fluidsim-wisdom-")) / "wisdom.json")
    if "FLUIDSIM_KERNEL_LISTS" not in os.environ:  # cold trials' kernel lists (runner.ahead), likewise
        os.environ["FLUIDSIM_KERNEL_LISTS"] = tempfile.mkdtemp(prefix="fluidsim-kernel-lists-")
