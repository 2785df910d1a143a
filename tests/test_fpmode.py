"""fluidsim.kernels.fpmode: flushing subnormals to zero."""
import numpy as np
import pandas as pd
import pytest

from fluidsim.config import validate

from .helpers import trial_frames

needs_x86 = pytest.mark.skipif(not __import__("fluidsim.kernels.fpmode", fromlist=["SUPPORTED"]).SUPPORTED,
                               reason="the flush is x86's MXCSR")


@needs_x86
def test_the_flush_zeroes_subnormals_in_every_thread_and_is_undone():
    import numba

    from fluidsim.kernels import fpmode
    from fluidsim.kernels.sources import add_source

    tiny = np.finfo(np.float32).tiny
    x = np.full((6, 6), tiny, np.float32)
    threads = min(2, numba.config.NUMBA_NUM_THREADS)
    threads_before = numba.get_num_threads()
    numba.set_num_threads(threads)  # the flush is set in the threads numba uses now, as the runner does
    before = fpmode.set_flush(True)
    try:
        assert fpmode.flushing()
        y = x.copy()
        add_source(y, x, np.float32(-0.5))  # tiny - tiny/2 is subnormal: flushed to zero
        assert not y.any() and float(np.float32(tiny) * np.float32(0.5)) == 0.0  # numpy too
        seen = np.zeros(threads, np.uint32)
        fpmode._mxcsr_update_threads(np.uint32(0), np.uint32(0xFFFFFFFF), seen)  # read every thread's register
        assert all(int(v) & fpmode.FLUSH == fpmode.FLUSH for v in seen)
        smallest = np.array([1, 0x3F800000], np.uint32).view(np.float32)  # 1.4e-45 and 1.0, made from their bits
        assert fpmode.subnormal_share([smallest]) == 0.5  # counted by bits, DAZ or not
    finally:
        fpmode.set_flush(before)
        numba.set_num_threads(threads_before)
    assert not fpmode.flushing()
    y = x.copy()
    add_source(y, x, np.float32(-0.5))
    assert (y == np.float32(tiny) * np.float32(0.5)).all() and y.all()  # gradual underflow again


@needs_x86
def test_a_trial_that_flushes_has_no_subnormals_and_leaves_the_process_as_it_was():
    from fluidsim.kernels.fpmode import flushing
    from fluidsim.report.tables import subnormal_table

    base = {"algorithm": "eulerian", "scene": "plume", "n": 128 * 128, "dt": 0.05, "frames": 40,
            "solver": {"dtype": "float32"}}
    gradual = trial_frames(base)
    assert max(f["subnormal_share"] for f in gradual) > 1e-3  # the far field decays through them
    flushed = trial_frames({**base, "flush_subnormals": True})
    assert max(f["subnormal_share"] for f in flushed) == 0.0 and not flushing()
    mass = [abs(a["mass"] - b["mass"]) / a["mass"] for a, b in zip(gradual, flushed)]
    assert max(mass) < 1e-6  # what is flushed is below 1.2e-38 a cell
    frames = pd.DataFrame([{**f, "source": "s", "run": r} for r, rows in (("g", gradual), ("f", flushed)) for f in rows])
    runs = pd.DataFrame([{"source": "s", "run": "g", "flush_subnormals": False, "steady_median_ms": 1.0},
                         {"source": "s", "run": "f", "flush_subnormals": True, "steady_median_ms": 1.0}])
    table = subnormal_table(frames, runs)
    assert table["run"].tolist() == ["g"] and not table["flush_subnormals"].iloc[0]


def test_the_flush_needs_the_jit():
    from fluidsim.strict import ConfigError

    with pytest.raises(ConfigError, match="flush_subnormals: .*jit"):
        validate({"name": "x", "algorithm": "eulerian", "scene": "plume", "n": 256, "jit": "off",
                  "flush_subnormals": True})
