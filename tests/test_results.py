"""The results folder under damage and contention: rows cut short are left out (and their trial
runs again), one writer per folder, and what a reader could not read is named."""
import subprocess
import sys
import textwrap

import numpy as np

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fluidsim.report.build import load
from fluidsim.results import ResultsError, ResultsFolder


def _frames(run, trial, count):
    return [{"run": run, "algorithm": "eulerian", "scene": "random", "n": 16, "trial": trial, "frame": f,
             "time_ns": 1000 + 10 * f + trial, "compile_ns": 0, "jit_ns": 0, "warmup": f == 0, "parcels": 16,
             "status": "ok", "mass": 1.0 + f / 7} for f in range(count)]


def _run_row(run, trial, count):
    return {"run": run, "algorithm": "eulerian", "scene": "random", "n": 16, "trial": trial, "status": "ok",
            "frames": count, "frames_run": count, "steady_median_ms": 0.001 * trial, "state_bytes": 16 * 40,
            "bytes_per_parcel": 40.0, "peak_rss_bytes": 10 ** 8}


def _folder(path, trials=((("a", 1), 3), (("a", 2), 3), (("b", 1), 4))):
    folder = ResultsFolder.create(path)
    folder.write_meta({"kind": "sweep", "plan": [[run, trial] for (run, trial), _ in trials], "configs": []})
    for (run, trial), count in trials:
        folder.append_trial(_frames(run, trial, count), _run_row(run, trial, count))
    folder.release()
    return path


@pytest.fixture(scope="module")
def intact(tmp_path_factory):
    return _folder(tmp_path_factory.mktemp("intact") / "results")


def _cut_copy(source, target, name, keep):
    """A copy of the folder ``source`` whose ``name`` keeps only its first ``keep`` bytes."""
    target.mkdir()
    for path in source.iterdir():
        data = path.read_bytes()
        (target / path.name).write_bytes(data[:keep] if path.name == name else data)
    return target


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
@pytest.mark.parametrize("name", ["frames.csv", "runs.csv"])
def test_a_file_cut_anywhere_in_its_last_row_loses_only_that_trial(name, data, intact, tmp_path_factory):
    """Cut at every offset of the last row (hypothesis picks them): --resume keeps every complete
    trial and leaves out (to run again) exactly the trial whose row was cut; the report reads the
    rest and names the line it left out."""
    text = (intact / name).read_bytes()
    last_start = text.rstrip(b"\n").rfind(b"\n") + 1
    keep = data.draw(st.integers(last_start, len(text)), label="bytes kept")
    folder_path = _cut_copy(intact, tmp_path_factory.mktemp("cut") / "results", name, keep)
    folder = ResultsFolder.resume(folder_path)
    folder.release()
    whole = keep == len(text)
    expected = {("a", 1), ("a", 2)} | ({("b", 1)} if whole else set())
    assert folder.finished_trials() == expected
    # said, unless runs.csv lost its last row whole (then that trial is simply not there yet)
    said = not whole and (name == "frames.csv" or keep > last_start)
    assert bool(folder.problems) == said
    problems = []
    frames, runs, _ = load(folder_path, problems)
    assert set(zip(runs["run"], runs["trial"])) == expected
    assert set(zip(frames["run"], frames["trial"])) == expected
    assert len(frames) == 3 + 3 + (4 if whole else 0)
    if said:
        assert any(name in line or "frames in frames.csv" in line for line in problems)


def test_a_damaged_middle_row_is_left_out_with_its_line(intact, tmp_path):
    folder_path = _cut_copy(intact, tmp_path / "results", "", 0)
    lines = (folder_path / "frames.csv").read_text().splitlines(keepends=True)
    lines[2] = "a,eulerian,random,16,1,x,oops\n"
    (folder_path / "frames.csv").write_text("".join(lines))
    folder = ResultsFolder.resume(folder_path)
    folder.release()
    assert folder.finished_trials() == {("a", 2), ("b", 1)}
    assert any("frames.csv line 3" in p for p in folder.problems)


def test_a_meta_json_that_is_not_json_is_named(intact, tmp_path):
    folder_path = _cut_copy(intact, tmp_path / "results", "meta.json", 10)
    with pytest.raises(ResultsError, match="meta.json"):
        ResultsFolder(folder_path).read_meta_checked()
    problems = []
    with pytest.raises(Exception, match="could be read"):
        load(folder_path, problems)


HOLD = textwrap.dedent("""
    import sys, time
    from fluidsim.results import ResultsFolder
    folder = ResultsFolder.create(sys.argv[1])
    print("locked", flush=True)
    time.sleep(60)
""")


def test_one_writer_per_folder(tmp_path):
    """A second writer (another process) is refused in one line while the first holds the folder;
    so is a --resume of it; once the first ends, the folder can be resumed."""
    path = tmp_path / "results"
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(path)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(ResultsError, match="another fluidsim sweep or run is writing here"):
            ResultsFolder.create(path)
        (path / "meta.json").write_text("{}")
        with pytest.raises(ResultsError, match="is writing here"):
            ResultsFolder.resume(path)
    finally:
        holder.kill()
        holder.wait()
    folder = ResultsFolder.resume(path)
    folder.release()
    with pytest.raises(ResultsError, match="already holds results"):
        ResultsFolder.create(path)


def _timed_set(path, points, seed):
    """A results folder whose trials have steady frames of ``ms`` (x a little noise) per point."""
    rng = np.random.default_rng(seed)
    folder = ResultsFolder.create(path)
    folder.write_meta({"kind": "sweep", "configs": [], "cpu_model": "test CPU", "git_commit": str(seed)})
    for (run, n), ms in points.items():
        for trial in (1, 2, 3):
            frames = _frames(run, trial, 10)
            for row in frames:
                row["n"] = n
                row["time_ns"] = int(1e6 * ms * (50 if row["warmup"] else rng.normal(1.0, 0.03)))
            row = _run_row(run, trial, 10)
            row["n"] = n
            folder.append_trial(frames, row)
    folder.release()
    return path


def test_compare_finds_a_slowdown_and_nothing_where_nothing_changed(tmp_path):
    """B is 1.5x slower at one point, the same at another; one point in each set alone. The
    slowdown's interval excludes 1, the unchanged one's holds it; --fail-above 10 exits 1 and
    --fail-above 80 exits 0; the points in one set are listed."""
    from typer.testing import CliRunner

    from fluidsim.cli import app

    a = _timed_set(tmp_path / "a", {("x-n16", 16): 1.0, ("x-n64", 64): 4.0, ("x-n256", 256): 9.0}, seed=1)
    b = _timed_set(tmp_path / "b", {("x-n16", 16): 1.5, ("x-n64", 64): 4.0, ("x-n1024", 1024): 20.0}, seed=2)
    from fluidsim.report.compare import compare

    table, only, problems = compare(a, b)
    by_n = table.set_index("n")
    assert by_n.loc[16, "change"] == "slower" and by_n.loc[16, "ci_low"] > 1.4 and abs(by_n.loc[16, "ratio"] - 1.5) < 0.05
    assert by_n.loc[64, "change"] == "no significant change" and by_n.loc[64, "ci_low"] < 1 < by_n.loc[64, "ci_high"]
    assert set(zip(only["n"], only["only_in"])) == {(256, "A"), (1024, "B")} and not problems
    runner = CliRunner()
    failed = runner.invoke(app, ["compare", str(a), str(b), "--out", str(tmp_path / "c1"), "--fail-above", "10"])
    assert failed.exit_code == 1, failed.output
    assert {"compare.md", "compare.csv", "compare.png", "compare.svg"} <= {p.name for p in (tmp_path / "c1").iterdir()}
    passed = runner.invoke(app, ["compare", str(a), str(b), "--out", str(tmp_path / "c2"), "--fail-above", "80"])
    assert passed.exit_code == 0, passed.output
    assert "Points in one set only" in passed.output
    missing = runner.invoke(app, ["compare", str(a), str(tmp_path / "nope")])
    assert missing.exit_code == 2 and "not a folder" in missing.stderr


def test_the_report_keys_rows_by_folder_where_folders_differ_and_pyperf_names_the_machine(tmp_path):
    """Two sets of the same points from different commits: Table 1 gets a row per folder (never
    one averaged row) and says why; the pyperf export carries each folder's machine."""
    import json

    import pandas as pd

    from fluidsim.report.build import build

    _timed_set(tmp_path / "sets" / "before", {("x-n16", 16): 1.0, ("x-n64", 64): 4.0}, seed=1)
    _timed_set(tmp_path / "sets" / "after", {("x-n16", 16): 2.0, ("x-n64", 64): 4.0}, seed=2)
    path = build(tmp_path / "sets", tmp_path / "report", pyperf=tmp_path / "report" / "suite.json")
    text = path.read_text()
    assert "keyed by results folder (`results`): the folders differ in commit" in text
    table = pd.read_csv(tmp_path / "report" / "table1.csv")
    assert sorted(zip(table["results"], table["n"])) == [("after", 16), ("after", 64), ("before", 16), ("before", 64)]
    by = table.set_index(["results", "n"])
    assert abs(by.loc[("after", 16), "steady_mean_ms"] / by.loc[("before", 16), "steady_mean_ms"] - 2) < 0.1
    suite = json.loads((tmp_path / "report" / "suite.json").read_text())
    metadata = [{**suite.get("metadata", {}), **bench.get("metadata", {}), **run.get("metadata", {})}
                for bench in suite["benchmarks"] for run in bench["runs"]]  # pyperf hoists what runs share
    assert {m["cpu_model_name"] for m in metadata} == {"test CPU"} and {m["fluidsim_commit"] for m in metadata} == {"1", "2"}
