"""fluidsim.memory: a run whose state cannot fit is refused before anything is written; the peak
resident set a reused worker records per trial."""
from pathlib import Path

import pytest

from .helpers import invoke, write_config


def test_a_state_that_cannot_fit_in_memory_is_refused_before_anything_is_written(tmp_path):
    from fluidsim.memory import available_bytes, estimate_bytes

    side = 10 ** 6  # 10^12 cells: terabytes
    assert estimate_bytes("eulerian", side * side, "float32") > (available_bytes() or 0)
    out = tmp_path / "out"
    result = invoke("run", write_config(tmp_path, n=side * side), "--out", out, "--no-progress")
    assert result.exit_code == 2 and "need about" in result.stderr and "lower n" in result.stderr, result.output
    assert len(result.stderr.strip().splitlines()) == 1 and not out.exists()
    result = invoke("sweep", write_config(tmp_path, sweep={"n": [256, side * side]}), "--out", out, "--no-progress")
    assert result.exit_code == 2 and "need about" in result.stderr and not out.exists()


@pytest.mark.skipif(not Path("/proc/self/clear_refs").exists(), reason="Linux's peak reset")
def test_a_reused_workers_peak_rss_is_reset_per_trial():
    """What a reused worker records per trial: after 256 MiB touched and freed, the reset peak
    is below the process's peak by most of it, and a later allocation shows again."""
    import subprocess
    import sys

    code = ("import numpy as np; from fluidsim.memory import peak_rss_bytes, reset_peak_rss\n"
            "a = np.ones(32 * 2 ** 20); del a\n"  # 256 MiB, returned to the system when freed
            "before = peak_rss_bytes(); assert reset_peak_rss(); after = peak_rss_bytes()\n"
            "b = np.ones(8 * 2 ** 20); again = peak_rss_bytes()\n"
            "print(before, after, again)")
    before, after, again = map(int, subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                                   check=True).stdout.split())
    assert before - after > 200 * 2 ** 20
    assert again - after > 48 * 2 ** 20  # 64 MiB touched after the reset


def test_trials_at_once_multiply_what_must_fit():
    from fluidsim.config import validate
    from fluidsim.memory import estimate_bytes, memory_problem

    config = validate({"name": "m", "algorithm": "eulerian", "n": 4096, "frames": 1, "trials": 4})
    one = estimate_bytes("eulerian", 4096)
    assert memory_problem([config], available=2 * one) is None
    problem = memory_problem([config], available=2 * one, at_once=3)
    assert problem and "3 trials at once" in problem and "--workers" in problem
