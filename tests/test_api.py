"""fluidsim.api: run, sweep and open_results from Python, the CLI's validation and errors, and
docs/api.md's worked example, run as written."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest

import fluidsim
from fluidsim.strict import ConfigError

from .conftest import ROOT

TINY = {"name": "tiny", "algorithm": "eulerian", "n": 64, "frames": 3, "trials": 1, "jit": "cached"}


def test_the_worked_example_in_docs_api_md_runs_as_written(tmp_path):
    text = (ROOT / "docs" / "api.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1
    exec(compile(blocks[0], "docs/api.md", "exec"), {"folder": tmp_path})  # noqa: S102  (the page's own code)
    assert (tmp_path / "tiny" / "report.md").exists() and (tmp_path / "sizes" / "runs.csv").exists()


@pytest.mark.fast
def test_bad_input_is_the_clis_one_line_naming_the_field_and_writes_nothing(tmp_path):
    for config, overrides, words in (
            ({**TINY, "n": True}, [], "n:"),
            ("name: x\nn: 64\nn: 256\n", [], "line 3: key 'n' is written twice"),
            (TINY, ["solver.iterations=0"], "solver.iterations"),
            ({**TINY, "sweep": {"n": [64, 256]}}, [], "sweep: a run takes one configuration"),
            (42, [], "config: expected a path, a dict or YAML text, got int")):
        with pytest.raises(ConfigError) as caught:
            fluidsim.run(config, overrides, out=tmp_path / "out")
        assert words in str(caught.value) and "\n" not in str(caught.value), str(caught.value)
    with pytest.raises(ConfigError, match="config file not found"):
        fluidsim.run(tmp_path / "missing.yaml")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(ConfigError, match=r"--out \(out=\): .* already exists"):
        fluidsim.run(TINY, out=tmp_path / "full")
    assert not (tmp_path / "out").exists()


def test_a_path_a_dict_and_yaml_text_are_one_config_and_check_raises_on_a_failed_trial(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text("name: tiny\nalgorithm: eulerian\nn: 64\nframes: 3\ntrials: 1\njit: cached\n")
    resolved = [fluidsim.run(config, ["solver.iterations=12"], out=tmp_path / name).meta["configs"][0]
                for name, config in (("path", path), ("dict", TINY), ("text", path.read_text()), ("str", str(path)))]
    assert all(config == resolved[0] for config in resolved) and resolved[0]["solver"]["iterations"] == 12
    with pytest.raises(fluidsim.TrialsFailed, match="1 of 1 trial.* did not end ok; first: tiny trial 1: timed out") as caught:
        fluidsim.run({**TINY, "timeout_s": 0.01}, out=tmp_path / "late", check=True)
    assert len(caught.value.results.failed) == 1 and (tmp_path / "late" / "runs.csv").exists()


@pytest.mark.fast
def test_opening_results_imports_no_numba():
    code = ("import sys, fluidsim\nresults = fluidsim.open_results(sys.argv[1])\n"
            "print(len(results.runs), len(results.frames), results.meta['configs'][0]['algorithm'], "
            "'numba' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code, str(ROOT / "results" / "essay")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    runs, frames, algorithm, numba = done.stdout.split()
    assert int(runs) == 60 and int(frames) == 600 and numba == "False"
    with pytest.raises(Exception, match="no meta.json"):
        fluidsim.open_results(ROOT / "docs")


def _children(pid: int) -> list[int]:
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as stat:
                    fields = stat.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry))
    return found


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads /proc for the child processes")
def test_ctrl_c_in_the_caller_stops_the_trial_process_and_keeps_what_finished(tmp_path):
    """KeyboardInterrupt in the calling process (SIGINT sent to it alone, as a notebook's
    interrupt is, not to its process group) kills the trial in flight; the folder keeps the
    trials that finished, and a resumed sweep completes it."""
    config = {"name": "long", "algorithm": "eulerian", "n": 64, "frames": 4000, "trials": 3, "jit": "cached",
              "threads": 1, "sweep": {"n": [64]}}  # one thread: two, beside the other tests, can crawl
    code = (f"import fluidsim\ntry:\n    fluidsim.sweep({config!r}, out={str(tmp_path / 'out')!r})\n"
            "except KeyboardInterrupt:\n    print('interrupted', flush=True)\n")
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True)
    deadline = time.time() + 120
    while not (tmp_path / "out" / "runs.csv").exists() and time.time() < deadline:  # the first trial finished
        time.sleep(0.2)
    assert (tmp_path / "out" / "runs.csv").exists(), parent.stderr.read() if parent.poll() is not None else "no trial ended"
    children = []
    while not children and time.time() < deadline:
        children = _children(parent.pid)
        time.sleep(0.05)
    assert children, "no trial process running"
    os.kill(parent.pid, signal.SIGINT)
    out, err = parent.communicate(timeout=60)
    assert "interrupted" in out, err
    time.sleep(0.5)
    assert not [c for c in children if os.path.exists(f"/proc/{c}") and
                open(f"/proc/{c}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"], "a trial process outlived Ctrl-C"
    kept = fluidsim.open_results(tmp_path / "out").runs
    assert len(kept) >= 1 and set(kept["status"]) == {"ok"}
