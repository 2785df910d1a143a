"""fluidsim.memory: a run whose state cannot fit is refused before anything is written."""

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
