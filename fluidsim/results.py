"""The results folder: the one module that knows its files' format.

Format history (bump SCHEMA_VERSION on any change a reader must know about):
  1  meta.json, frames.csv (one row per frame), runs.csv (one row per trial), state/*.npz.
     profiles.csv (final profiles against published data) where a scene has them; a reader
     that does not know it loses nothing else.

Every file is written atomically (a temporary file in the same folder, then os.replace),
and the CSV files are rewritten whole after each finished trial, so a crash or Ctrl-C loses
at most the trial in flight and never leaves a half-written file.
"""
from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

SCHEMA_VERSION = 1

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
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def _csv_text(rows: list[dict[str, Any]], leading: tuple[str, ...]) -> str:
    columns = list(leading)
    for row in rows:
        for key in row:
            if key not in columns:
                columns.append(key)
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=columns, lineterminator="\n")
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



def _read_rows(path: Path) -> list[dict[str, Any]]:
    """The rows of a CSV file this module wrote, as text (so rewriting them changes no byte)."""
    if not path.is_file():
        return []
    with path.open(newline="") as handle:
        return [dict(row) for row in csv.DictReader(handle)]


class ResultsFolder:
    """A results folder being written (``create``) or read (``open``)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._frames: list[dict[str, Any]] = []
        self._runs: list[dict[str, Any]] = []
        self._profiles: list[dict[str, Any]] = []

    @classmethod
    def resume(cls, path: str | Path) -> "ResultsFolder":
        """An existing folder, its rows loaded (as the text written) so new trials append to them."""
        folder = cls(path)
        if not (folder.path / "meta.json").is_file():
            raise FileNotFoundError(f"{folder.path}: no meta.json here; --resume takes a folder written by `fluidsim sweep`")
        folder._frames = _read_rows(folder.path / "frames.csv")
        folder._runs = _read_rows(folder.path / "runs.csv")
        folder._profiles = _read_rows(folder.path / "profiles.csv")
        return folder

    def finished_trials(self) -> set[tuple[str, int]]:
        """(run, trial) of every trial recorded in runs.csv, whatever its status."""
        return {(str(row["run"]), int(row["trial"])) for row in self._runs}

    @classmethod
    def create(cls, path: str | Path) -> "ResultsFolder":
        """A new folder; refuses one that already holds results so nothing is overwritten."""
        path = Path(path)
        if path.exists() and any(path.iterdir()):
            raise FileExistsError(f"{path} already holds files; choose another --out folder or remove it")
        path.mkdir(parents=True, exist_ok=True)
        return cls(path)

    # -- writing -----------------------------------------------------------------------
    def write_meta(self, meta: dict[str, Any]) -> None:
        meta = {"schema_version": SCHEMA_VERSION, **meta}
        atomic_write_text(self.path / "meta.json", json.dumps(meta, indent=2, sort_keys=False, default=str) + "\n")

    def append_trial(self, frame_rows: list[dict[str, Any]], run_row: dict[str, Any],
                     profile_rows: list[dict[str, Any]] = ()) -> None:
        """Add one finished trial's frames, summary and profiles; each CSV file is rewritten
        atomically (profiles.csv, written only once a trial has profiles, before runs.csv, so
        a trial in runs.csv has all its files)."""
        self._frames.extend(frame_rows)
        self._runs.append(run_row)
        atomic_write_text(self.path / "frames.csv", _csv_text(self._frames, FRAME_COLUMNS))
        if profile_rows:
            self._profiles.extend(profile_rows)
            atomic_write_text(self.path / "profiles.csv", _csv_text(self._profiles, PROFILE_COLUMNS))
        atomic_write_text(self.path / "runs.csv", _csv_text(self._runs, RUN_COLUMNS))

    def state_path(self, run: str, trial: int) -> Path:
        return self.path / "state" / f"{run}-trial{trial}.npz"

    # -- reading -----------------------------------------------------------------------
    def read_meta(self) -> dict[str, Any]:
        return json.loads((self.path / "meta.json").read_text())

    def read_frames(self):
        import pandas as pd

        return pd.read_csv(self.path / "frames.csv")

    def read_profiles(self):
        """profiles.csv as a DataFrame (empty where no trial had profiles)."""
        import pandas as pd

        path = self.path / "profiles.csv"
        return pd.read_csv(path) if path.is_file() else pd.DataFrame(columns=list(PROFILE_COLUMNS))

    def read_runs(self):
        import pandas as pd

        return pd.read_csv(self.path / "runs.csv")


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
