"""The results folder under damage and contention: rows cut short are left out (and their trial
runs again), one writer per folder, and what a reader could not read is named."""
import subprocess
import sys
import textwrap

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fluidsim.report.build import read_results
from fluidsim.results import ResultsError, ResultsFolder

from .helpers import frame_rows, run_row


def _folder(path, trials=((("a", 1), 3), (("a", 2), 3), (("b", 1), 4))):
    folder = ResultsFolder.create(path)
    folder.write_meta({"kind": "sweep", "plan": [[run, trial] for (run, trial), _ in trials], "configs": []})
    for (run, trial), count in trials:
        folder.append_trial(frame_rows(run, trial, count), run_row(run, trial, count))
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
    whole = keep == len(text)
    expected = {("a", 1), ("a", 2)} | ({("b", 1)} if whole else set())
    # said, unless runs.csv lost its last row whole (then that trial is simply not there yet)
    said = not whole and (name == "frames.csv" or keep > last_start)
    problems = []
    frames, runs, _ = read_results(folder_path, problems)  # a report reads the damaged folder as it is
    assert set(zip(runs["run"], runs["trial"])) == expected
    assert set(zip(frames["run"], frames["trial"])) == expected
    assert len(frames) == 3 + 3 + (4 if whole else 0)
    if said:
        assert any(name in line or "frames in frames.csv" in line for line in problems)
    folder = ResultsFolder.resume(folder_path)
    folder.release()
    assert folder.finished_trials() == expected
    assert bool(folder.problems) == said
    # --resume leaves the files clean: the cut row gone, every other byte as written
    problems = []
    frames, runs, _ = read_results(folder_path, problems)
    assert not problems and len(frames) == 3 + 3 + (4 if whole else 0)
    assert set(zip(runs["run"], runs["trial"])) == expected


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
        read_results(folder_path, problems)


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


def test_a_trial_is_appended_as_the_bytes_a_rewrite_gives(tmp_path):
    """Recording a trial writes its own rows: the files grow in place (the same inode, the rows
    before untouched) and hold exactly what a whole rewrite would; a trial that brings a new
    column rewrites the file once, with the union header."""
    from fluidsim.results import FRAME_COLUMNS, RUN_COLUMNS, _csv_text

    folder = ResultsFolder.create(tmp_path / "r")
    frames, runs = [], []

    def add(trial, extra=None):
        rows = frame_rows("a", trial, 3)
        if extra:
            for row in rows:
                row[extra] = 0.5
        run = {"run": "a", "algorithm": "eulerian", "scene": "random", "n": 16, "trial": trial, "status": "ok",
               "frames_run": 3}
        frames.extend(rows)
        runs.append(run)
        folder.append_trial(rows, run)

    add(1)
    inode = (tmp_path / "r" / "frames.csv").stat().st_ino
    for trial in (2, 3, 4):
        add(trial)
        assert (tmp_path / "r" / "frames.csv").stat().st_ino == inode  # appended, not replaced
    assert (tmp_path / "r" / "frames.csv").read_text() == _csv_text(frames, FRAME_COLUMNS)
    add(5, extra="new_diagnostic")
    assert (tmp_path / "r" / "frames.csv").stat().st_ino != inode  # rewritten once, atomically
    assert (tmp_path / "r" / "frames.csv").read_text() == _csv_text(frames, FRAME_COLUMNS)
    add(6)
    assert (tmp_path / "r" / "frames.csv").read_text() == _csv_text(frames, FRAME_COLUMNS)
    assert (tmp_path / "r" / "runs.csv").read_text() == _csv_text(runs, RUN_COLUMNS)
    folder.release()
