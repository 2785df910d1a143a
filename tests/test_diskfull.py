"""A disk that fills in the middle of a sweep, injected (tests/fullfs/sitecustomize.py makes every
write to the files a pattern names fail with ENOSPC, in the sweep and in its trial processes):
whichever write fails — a results file, meta.json, a state file, a trial's temporary file or the
numba cache — the sweep stops with one line naming the path and exits 1, every finished trial
kept whole; ``--resume`` removes the temporaries left behind and completes the sweep once the
disk has space."""
import errno
import json
import os
import subprocess
import sys

import pandas as pd
import pytest
import yaml

from fluidsim.diskfull import DiskFull, full_path, is_full
from fluidsim.results import ResultsFolder, append_bytes

from .conftest import ROOT
from .helpers import frame_rows, invoke

FULLFS = ROOT / "tests" / "fullfs"
CONFIG = {"name": "w", "algorithm": "eulerian", "scene": "random", "n": 16, "frames": 2, "trials": 4, "dt": 0.1,
          "seed": 4, "jit": "off", "threads": 1}


def _sweep(tmp_path, pattern, skip, *args, **changes):
    path = tmp_path / "w.yaml"
    path.write_text(yaml.safe_dump({**CONFIG, **changes}))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(FULLFS), str(ROOT), os.environ.get("PYTHONPATH", "")]),
           "FLUIDSIM_TEST_FULL": pattern, "FLUIDSIM_TEST_FULL_SKIP": str(skip),
           "FLUIDSIM_TEST_FULL_COUNT": str(tmp_path / "count")}
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "fluidsim", "sweep", str(path), "--out", str(out), "--no-progress",
                           *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    return done, out


CASES = {  # what fills: (pattern, files written before it fills, sweep options, config changes, the path named)
    "frames.csv": ("*frames.csv*", 2, ("--workers", "2"), {}, "/out/frames.csv"),
    "runs.csv": ("*runs.csv*", 1, (), {}, "/out/runs.csv"),
    "meta.json": ("*meta.json*", 2, (), {}, "/out/meta.json"),
    "state file": ("*/state/.w-trial3.npz*", 0, ("--save-state",), {}, "/out/state/w-trial3.npz"),
    "trial temporary": ("*result.json*", 2, (), {}, "/out/.scratch/fluidsim-trial-"),
    "reused worker's temporary": ("*result.json*", 2, ("--workers", "2"), {}, "/out/.scratch/fluidsim-trial-"),
    "numba cache": ("*fluidsim-numba-*", 0, (), {"jit": "cold", "trials": 1}, "(the numba cache)"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_full_disk_stops_the_sweep_in_one_line_and_resume_completes_it(case, tmp_path):
    pattern, skip, args, changes, named = CASES[case]
    done, out = _sweep(tmp_path, pattern, skip, *args, **changes)
    assert done.returncode == 1, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert lines[0].startswith("fluidsim: error: ") and named in lines[0], lines[0]
    assert "no space left on the device (ENOSPC)" in lines[0] and f"--resume {out}" in lines[0]
    trials = changes.get("trials", CONFIG["trials"])
    kept = pd.read_csv(out / "runs.csv") if (out / "runs.csv").is_file() else pd.DataFrame(columns=["trial"])
    assert len(kept) < trials
    if len(kept):  # every trial kept is whole: all its frames, nothing of another
        frames = pd.read_csv(out / "frames.csv")
        assert sorted(frames.groupby("trial").size().items()) == [(t, CONFIG["frames"]) for t in sorted(kept["trial"])]
    if "--save-state" in args:
        assert sorted(p.name for p in (out / "state").iterdir()) == [f"w-trial{t}.npz" for t in sorted(kept["trial"])]
    assert "stopped after" in json.loads((out / "meta.json").read_text())["status"] or case == "meta.json"
    (out / ".scratch" / "fluidsim-trial-left").mkdir(parents=True)  # what a kill would leave
    (out / ".frames.csv.left.tmp").write_text("half")
    resumed = invoke("sweep", "--resume", out, "--no-progress", *[a for a in args if a != "--save-state"],
                     *(["--save-state"] if "--save-state" in args else []))
    assert resumed.exit_code == 0, resumed.output
    runs = pd.read_csv(out / "runs.csv")
    assert sorted(runs["trial"]) == list(range(1, trials + 1)) and (runs["status"] == "ok").all()
    assert len(pd.read_csv(out / "frames.csv")) == trials * CONFIG["frames"]
    assert not (out / ".scratch").exists() and not list(out.glob(".*.tmp"))


def test_an_append_that_fails_is_cut_back_and_records_nothing(tmp_path, monkeypatch):
    folder = ResultsFolder.create(tmp_path / "r")
    folder.append_trial(frame_rows("a", 1, 3), {"run": "a", "trial": 1, "status": "ok", "frames_run": 3})
    before = {name: (tmp_path / "r" / name).read_bytes() for name in ("frames.csv", "runs.csv")}
    real = os.write

    def full_on_runs(fd, data):
        if os.readlink(f"/proc/self/fd/{fd}").endswith("runs.csv"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd, data)

    monkeypatch.setattr(os, "write", full_on_runs)
    with pytest.raises(DiskFull, match="runs.csv: no space left"):
        folder.append_trial(frame_rows("a", 2, 3), {"run": "a", "trial": 2, "status": "ok", "frames_run": 3})
    monkeypatch.undo()
    assert {name: (tmp_path / "r" / name).read_bytes() for name in before} == before  # frames.csv cut back
    assert folder.finished_trials() == {("a", 1)} and len(folder._frames) == 3
    folder.release()


def test_append_bytes_cuts_a_short_write_back(tmp_path, monkeypatch):
    path = tmp_path / "f"
    path.write_bytes(b"kept\n")
    real = os.write
    calls = []

    def half_then_full(fd, data):
        calls.append(len(data))
        if len(calls) == 1:
            return real(fd, bytes(data[:3]))  # a short write, then no space
        raise OSError(errno.EDQUOT, os.strerror(errno.EDQUOT))

    monkeypatch.setattr(os, "write", half_then_full)
    with pytest.raises(DiskFull, match="disk quota exceeded"):
        append_bytes(path, b"row 1\nrow 2\n")
    monkeypatch.undo()
    assert path.read_bytes() == b"kept\n"


def test_a_full_disk_is_told_by_errno_through_wrapped_errors():
    inner = OSError(errno.ENOSPC, "No space left on device", "/x/index.nbi")
    try:
        try:
            raise inner
        except OSError as exc:
            raise RuntimeError("Failed in nopython mode pipeline") from exc
    except RuntimeError as wrapped:
        assert is_full(wrapped) and full_path(wrapped) == "/x/index.nbi"
    assert not is_full(OSError(errno.EACCES, "Permission denied"))
    assert is_full(RuntimeError("OSError: [Errno 28] No space left on device"))


def test_disk_full_crosses_processes_with_its_path_and_errno():
    import pickle

    from fluidsim.diskfull import full_error_of, full_line

    quota = DiskFull("/r/frames.csv", errno.EDQUOT)
    again = pickle.loads(pickle.dumps(quota))
    assert (again.path, again.errno, str(again)) == (quota.path, quota.errno, str(quota))
    said = full_line(OSError(errno.EDQUOT, "Disk quota exceeded"), "/a path/with spaces")
    assert str(full_error_of(said[5:])) == "/a path/with spaces: disk quota exceeded (EDQUOT)"
