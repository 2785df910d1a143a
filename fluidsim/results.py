"""The results folder: the one module that knows its files' format.

Format history (bump SCHEMA_VERSION on any change a reader must know about):
  1  meta.json, frames.csv (one row per frame), runs.csv (one row per trial), state/*.npz.
     profiles.csv (final profiles against published data) where a scene has them; a reader
     that does not know it loses nothing else.

meta.json and state files are written atomically (a temporary file in the same folder, then
os.replace). A finished trial's rows are appended to the CSV files, runs.csv last, so recording
a trial costs time in its own rows, not in the folder's: a file is rewritten whole (atomically)
only when a trial brings a column it lacks. An append that fails is cut back to where it began;
a crash in the middle of one leaves at most a last line cut short or rows of a trial runs.csv
does not hold, which every reader leaves out and ``--resume`` removes. A full disk (ENOSPC,
EDQUOT) raises ``DiskFull`` naming the path. A crash or Ctrl-C loses at most the trials in flight.
"""
from __future__ import annotations

import csv
import io
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .diskfull import full_as

SCHEMA_VERSION = 1

SCRATCH = ".scratch"
"""A results folder's trial temporaries (a trial's spec, result and state on their way, a cold
trial's numba cache, a reused worker's log): removed when the run ends, and by ``--resume``
after a crash."""

FRAME_COLUMNS = ("run", "algorithm", "scene", "n", "trial", "frame", "time_ns", "compile_ns", "jit_ns",
                 "warmup", "parcels", "status")
"""Leading columns of frames.csv; ``<stage>_ns`` columns follow, then the diagnostics."""

RUN_COLUMNS = ("run", "algorithm", "scene", "n", "trial", "status")
"""Leading columns of runs.csv; the run's parameters and statistics follow."""

PROFILE_COLUMNS = ("run", "algorithm", "scene", "n", "trial", "profile", "position", "value", "published")
"""Columns of profiles.csv: a final state's profile beside the published data (e.g. Ghia's)."""


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the new one, never a part."""
    path = Path(path)
    tmp = None
    with full_as(path):
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(tmp, path)
        except BaseException:
            if tmp is not None and os.path.exists(tmp):
                os.unlink(tmp)
            raise


def append_bytes(path: Path, data: bytes) -> None:
    """Append ``data`` to the file at ``path`` (flushed to the disk); a write that fails is cut
    back to the size the file had, so the file never ends in part of ``data``."""
    with full_as(path):
        fd = os.open(path, os.O_WRONLY | os.O_APPEND)
        try:
            size = os.fstat(fd).st_size
            try:
                view = memoryview(data)
                while view:
                    view = view[os.write(fd, view):]
                os.fsync(fd)
            except BaseException:
                try:
                    os.ftruncate(fd, size)
                except OSError:
                    pass
                raise
        finally:
            os.close(fd)


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def _columns(rows: list[dict[str, Any]], leading: tuple[str, ...] | list[str]) -> list[str]:
    """``leading``, then every other key of ``rows`` in the order rows bring them."""
    columns = list(leading)
    known = set(columns)
    for row in rows:
        for key in row:
            if key not in known:
                known.add(key)
                columns.append(key)
    return columns


def _csv_text(rows: list[dict[str, Any]], leading: tuple[str, ...], columns: list[str] | None = None,
              header: bool = True) -> str:
    columns = _columns(rows, leading) if columns is None else columns
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=columns, lineterminator="\n")
    if header:
        writer.writeheader()
    for row in rows:
        writer.writerow({key: _cell(value) for key, value in row.items()})
    return out.getvalue()


def _cell(value: Any) -> Any:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return value



INTEGER_KEYS = {"frames.csv": ("trial", "frame", "time_ns"), "runs.csv": ("trial", "frames_run"),
                "profiles.csv": ("trial",)}
"""Columns each readable row must hold as integers (a row cut short, or damaged, rarely does)."""


class ResultsError(ValueError):
    """A results folder that cannot be written or read as asked; ``str()`` is one line."""


def _read_rows(path: Path, problems: list[str] | None = None) -> list[dict[str, Any]]:
    """The rows of a CSV file this module wrote, as text (so rewriting them changes no byte).

    Every file is written whole and atomically, so a damaged one was damaged outside fluidsim
    (a copy cut short, a full disk, an edit): a row without all its fields, without its end of
    line (the last, cut short), or whose key columns are not integers is left out, with a line
    naming the file and the line in ``problems``."""
    if not path.is_file():
        return []
    text = path.read_bytes().decode("utf-8", errors="replace")
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader, None)
        records = [(reader.line_num, fields) for fields in reader]
    except csv.Error as exc:
        if problems is not None:
            problems.append(f"{path.name}: not a CSV file fluidsim wrote ({exc}); left out")
        return []
    if not header or header[0] != "run":
        if problems is not None and text:
            problems.append(f"{path.name} line 1: not the header fluidsim writes; the file is left out")
        return []
    integers = [header.index(k) for k in INTEGER_KEYS.get(path.name, ()) if k in header]
    rows = []
    for number, (line, fields) in enumerate(records):
        problem = None
        if len(fields) != len(header):
            problem = f"{len(fields)} of {len(header)} fields"
        elif number == len(records) - 1 and not text.endswith("\n"):
            problem = "cut short (no end of line)"
        elif not fields[0] or not all(fields[k].lstrip("-").isdigit() for k in integers):
            problem = "a key column is not what fluidsim writes"
        if problem:
            if problems is not None:
                problems.append(f"{path.name} line {line}: {problem}; left out")
            continue
        rows.append(dict(zip(header, fields)))
    return rows


class ResultsFolder:
    """A results folder being written (``create``) or read (``open``)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._frames: list[dict[str, Any]] = []
        self._runs: list[dict[str, Any]] = []
        self._profiles: list[dict[str, Any]] = []
        self._lock: int | None = None
        self._written: dict[str, list[str]] = {}  # a CSV file's columns as this writer last wrote it
        self._meta_text: str | None = None
        self._loaded = False  # a reader loads the files on its first read; a writer holds its rows
        self.problems: list[str] = []
        """What could not be read (a line each: file, line, why), for the caller to say."""
        self.cleared: list[str] = []
        """Leftover temporaries ``resume`` removed (paths relative to the folder)."""

    @classmethod
    def resume(cls, path: str | Path) -> "ResultsFolder":
        """An existing folder, its rows loaded (as the text written) so new trials append to them,
        locked for this writer. A trial counts as finished only if runs.csv has its row and
        frames.csv all its frames: one whose rows are damaged (``problems`` says which) is left
        out of all three files and runs again."""
        folder = cls(path)
        if not (folder.path / "meta.json").is_file():
            raise ResultsError(f"{folder.path}: no meta.json here; --resume takes a folder written by `fluidsim sweep`")
        folder.lock()
        folder._load()
        folder.cleared = folder.clear_temporaries()
        for name, rows, leading in folder._files():  # the files as read: rows of no finished trial gone
            if rows or (folder.path / name).exists():
                folder._rewrite(name, rows, leading)
        return folder

    def clear_temporaries(self) -> list[str]:
        """Remove what a run killed in its middle left behind: the scratch folder and the
        temporary files of atomic writes. Returns the paths removed (relative to the folder)."""
        removed = []
        scratch = self.path / SCRATCH
        if scratch.exists():
            shutil.rmtree(scratch, ignore_errors=True)
            removed.append(SCRATCH)
        for where in (self.path, self.path / "state", self.path / "reference"):
            if where.is_dir():
                for leftover in sorted(where.glob(".*.tmp")):
                    leftover.unlink(missing_ok=True)
                    removed.append(str(leftover.relative_to(self.path)))
        return removed

    @property
    def scratch(self) -> Path:
        """The folder for this run's trial temporaries (SCRATCH)."""
        return self.path / SCRATCH

    def _load(self) -> None:
        """The three CSV files' readable rows, whole trials only: a trial counts if runs.csv has
        its row and frames.csv all its ``frames_run`` frames; the rows of any other trial are left
        out of all three (and said in ``problems``), so a resume runs it again and a report counts
        it missing."""
        frames = _read_rows(self.path / "frames.csv", self.problems)
        runs = _read_rows(self.path / "runs.csv", self.problems)
        profiles = _read_rows(self.path / "profiles.csv", self.problems)
        have: dict[tuple[str, int], int] = {}
        for row in frames:
            key = (row["run"], int(row["trial"]))
            have[key] = have.get(key, 0) + 1
        kept = []
        for row in runs:
            key = (row["run"], int(row["trial"]))
            if "frames_run" not in row or have.get(key, 0) == int(row["frames_run"]):
                kept.append(row)
            else:
                self.problems.append(f"runs.csv: {key[0]} trial {key[1]} has {have.get(key, 0)} of its "
                                     f"{row['frames_run']} frames in frames.csv; left out")
        done = {(row["run"], int(row["trial"])) for row in kept}
        self._runs = kept
        self._frames = [row for row in frames if (row["run"], int(row["trial"])) in done]
        self._profiles = [row for row in profiles if (row["run"], int(row["trial"])) in done]
        self._loaded = True

    def finished_trials(self) -> set[tuple[str, int]]:
        """(run, trial) of every trial recorded in runs.csv, whatever its status."""
        return {(str(row["run"]), int(row["trial"])) for row in self._runs}

    @classmethod
    def create(cls, path: str | Path) -> "ResultsFolder":
        """A new folder, locked for this writer; refuses one that already holds results (so
        nothing is overwritten) or that another writer holds."""
        folder = cls(path)
        if folder._holds_files():
            raise ResultsError(f"{folder.path}: already holds results; choose another --out folder, or continue "
                               f"that sweep with --resume {folder.path}")
        with full_as(folder.path):
            folder.path.mkdir(parents=True, exist_ok=True)
        folder.lock()
        folder._loaded = True  # nothing to read: its rows are the ones it appends
        if folder._holds_files():  # written between the look and the lock: by a writer now finished
            folder.release()
            raise ResultsError(f"{folder.path}: already holds results; choose another --out folder")
        return folder

    def _holds_files(self) -> bool:
        return self.path.exists() and any(self.path.iterdir())

    def lock(self) -> None:
        """Hold the folder's lock (an exclusive flock on the folder itself, released when this
        process ends or ``release`` is called): one writer per folder, no file of its own.
        Another holder is refused in one line."""
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            return
        fd = os.open(self.path, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise ResultsError(f"{self.path}: another fluidsim sweep or run is writing here; wait for it to end, or "
                               "choose another --out folder") from None
        self._lock = fd

    def release(self) -> None:
        if self._lock is not None:
            os.close(self._lock)  # closing the descriptor drops the flock
            self._lock = None

    # -- writing -----------------------------------------------------------------------
    def write_meta(self, meta: dict[str, Any]) -> None:
        """meta.json, written atomically where it changed since this writer last wrote it."""
        meta = {"schema_version": SCHEMA_VERSION, **meta}
        text = json.dumps(meta, indent=2, sort_keys=False, default=str) + "\n"
        if text != self._meta_text:
            atomic_write_text(self.path / "meta.json", text)
            self._meta_text = text

    def _files(self):
        return (("frames.csv", self._frames, FRAME_COLUMNS), ("profiles.csv", self._profiles, PROFILE_COLUMNS),
                ("runs.csv", self._runs, RUN_COLUMNS))

    def _rewrite(self, name: str, rows: list[dict[str, Any]], leading: tuple[str, ...]) -> None:
        columns = _columns(rows, leading)
        atomic_write_text(self.path / name, _csv_text(rows, leading, columns))
        self._written[name] = columns

    def append_trial(self, frame_rows: list[dict[str, Any]], run_row: dict[str, Any],
                     profile_rows: list[dict[str, Any]] = ()) -> None:
        """Add one finished trial's frames, profiles and summary, in that order, so a trial in
        runs.csv has all its rows. Each file gets the trial's rows appended (the bytes a whole
        rewrite would give), or, where a row brings a new column, is rewritten atomically. Where
        a write fails (``DiskFull`` on a full disk), the files already appended are cut back and
        runs.csv does not hold the trial (a file already rewritten for a new column keeps its rows,
        which every reader leaves out, runs.csv lacking the trial, and ``--resume`` removes)."""
        appended: list[tuple[Path, int]] = []
        held = [(rows, len(rows)) for _, rows, _ in self._files()]
        try:
            for (name, rows, leading), new in zip(self._files(), (frame_rows, list(profile_rows), [run_row])):
                if not new and name != "runs.csv":
                    continue
                rows.extend(new)
                path = self.path / name
                columns = self._written.get(name)
                if columns is None or not path.is_file() or len(_columns(new, columns)) != len(columns):
                    self._rewrite(name, rows, leading)
                else:
                    size = path.stat().st_size
                    append_bytes(path, _csv_text(new, leading, columns, header=False).encode())
                    appended.append((path, size))
        except BaseException:
            for rows, length in held:
                del rows[length:]
            for path, size in appended:
                try:
                    os.truncate(path, size)
                except OSError:
                    pass
            raise

    def state_path(self, run: str, trial: int) -> Path:
        return self.path / "state" / f"{run}-trial{trial}.npz"

    # -- reading -----------------------------------------------------------------------
    def read_meta(self) -> dict[str, Any]:
        return json.loads((self.path / "meta.json").read_text())

    def read_meta_checked(self) -> dict[str, Any]:
        """meta.json, or ResultsError naming the folder where it is not JSON."""
        try:
            return self.read_meta()
        except (OSError, ValueError) as exc:
            raise ResultsError(f"{self.path / 'meta.json'}: cannot be read ({exc}); it is not a results folder "
                               "fluidsim can use") from None

    def _table(self, rows: str, leading: tuple[str, ...]):
        """The rows held in attribute ``rows`` (whole trials: ``_load``, on a reader's first read)
        as a DataFrame, typed as pandas reads the file."""
        import pandas as pd

        if not self._loaded:
            self._load()
        found = getattr(self, rows)
        if not found:
            return pd.DataFrame(columns=list(leading))
        return pd.read_csv(io.StringIO(_csv_text(found, leading)))

    def read_frames(self):
        return self._table("_frames", FRAME_COLUMNS)

    def read_profiles(self):
        """profiles.csv as a DataFrame (empty where no trial had profiles)."""
        return self._table("_profiles", PROFILE_COLUMNS)

    def read_runs(self):
        return self._table("_runs", RUN_COLUMNS)


def save_state(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write a state ``.npz`` atomically."""
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    atomic_write_bytes(path, buffer.getvalue())


def load_state(path: Path) -> dict[str, np.ndarray]:
    """The exported arrays of a state file (``density``, ``u``, ``v`` or ``x``, ``y``, ...)."""
    with np.load(path) as data:
        return {key: data[key] for key in data.files if not key.startswith(CHECKPOINT)}


CHECKPOINT = "checkpoint."
"""Prefix of a state file's restart keys: the solver's arrays, ``frames``, ``time``, ``config``."""


def state_with_checkpoint(export: dict[str, np.ndarray], checkpoint: dict[str, np.ndarray], config: dict,
                          frames: int, time: float) -> dict[str, np.ndarray]:
    """What ``--save-state`` writes: the exported arrays, and all a restart needs."""
    out = dict(export)
    out.update({CHECKPOINT + key: value for key, value in checkpoint.items()})
    out[CHECKPOINT + "frames"] = np.asarray(frames)
    out[CHECKPOINT + "time"] = np.asarray(time)
    out[CHECKPOINT + "config"] = np.asarray(json.dumps(config, sort_keys=True))
    return out


def load_checkpoint(path: Path) -> dict:
    """{arrays, frames, time, config} of a state file written by ``--save-state``."""
    with np.load(path) as data:
        keys = [k for k in data.files if k.startswith(CHECKPOINT)]
        if not keys:
            raise ValueError(f"{path} holds no checkpoint; write one with fluidsim run --save-state")
        raw = {k[len(CHECKPOINT):]: data[k] for k in keys}
    meta = {key: raw.pop(key) for key in ("frames", "time", "config")}
    return {"arrays": raw, "frames": int(meta["frames"]), "time": float(meta["time"]),
            "config": json.loads(str(meta["config"]))}


def reference_runs(meta: dict) -> dict[str, dict]:
    """meta.json's reference runs by label: ``references`` (label -> config, state, steady
    median), or the lone ``reference`` of folders written before references had labels."""
    if meta.get("references"):
        return dict(meta["references"])
    return {"": meta["reference"]} if meta.get("reference") else {}
