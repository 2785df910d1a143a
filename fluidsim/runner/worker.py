"""Entry point of a trial process: ``python -m fluidsim.runner.worker SPEC OUT`` runs one trial;
``python -m fluidsim.runner.worker --serve`` (a reused worker) runs one trial for each line
``SPEC<TAB>OUT`` read on stdin, until stdin closes.

SPEC is a JSON file {config, trial, threads, slots, state_path, restart_path, vtk_dir} (slots:
how many trials the machine runs at once, which share its cores among compile_workers); OUT receives the
TrialResult as JSON, written atomically. On stdout, each finished frame prints ``frame K`` (after
the frame's timer stopped) for the parent's progress; a served trial begins with ``start`` and
ends with ``done``; a write that found the disk full prints ``full ERRNO PATH`` instead of a
result (the parent stops the sweep: the trial is no result). A reused worker says these on the
descriptor FLUIDSIM_PROTOCOL_FD names, its stdout going to its log. The process dies with its parent, even one killed by SIGKILL.
"""
from __future__ import annotations

import json
import os
import sys
import traceback
from dataclasses import asdict
from pathlib import Path

from .parent import die_with_parent

PROTOCOL_ENV = "FLUIDSIM_PROTOCOL_FD"
"""A file descriptor for the lines to the parent (a reused worker's: what a trial or a plugin
prints on stdout cannot garble them); stdout where unset."""

_protocol = None


def _say(line: str) -> None:
    global _protocol
    if _protocol is None:
        fd = os.environ.get(PROTOCOL_ENV, "")
        _protocol = os.fdopen(int(fd), "w", buffering=1) if fd.isdigit() else sys.stdout
    _protocol.write(line + "\n")
    _protocol.flush()


def _full_said(exc: BaseException) -> str:
    """The ``full ERRNO PATH`` line of a full-disk error."""
    from ..diskfull import full_error, full_line

    return full_line(full_error(exc), _full_where(exc))


def _full_where(exc: BaseException) -> str:
    """The path a full-disk error was writing: its filename, else numba's cache folder where the
    error came from numba's cache, else the trial's working folder."""
    from ..diskfull import full_path

    found = full_path(exc)
    if found:
        return found
    if "numba" in "".join(traceback.format_exception(exc)) and os.environ.get("NUMBA_CACHE_DIR"):
        return f"{os.environ['NUMBA_CACHE_DIR']} (the numba cache)"
    return os.getcwd()


def run_one(spec_path: Path, out_path: Path, fresh: bool) -> bool:
    """One trial from its spec file; False where a write found the disk full (said on stdout)."""
    from ..config import validate
    from ..cpus import resolve_threads
    from .ahead import start_helpers

    spec = json.loads(spec_path.read_text())
    config = validate(spec["config"])
    workers = resolve_threads(config.compile_workers, spec.get("slots", 1))[0]
    # a cold trial's helpers first: their start-up runs beside this process's imports (numba's)
    helpers = start_helpers(config, spec["threads"], workers)

    from ..diskfull import is_full
    from ..memory import reset_peak_rss
    from ..results import atomic_write_text, load_checkpoint, save_state, state_with_checkpoint
    from .frames import run_trial
    from .trial import TrialResult

    scope = "trial" if not fresh and reset_peak_rss() else "process"

    def on_frame(frame: int) -> None:
        _say(f"frame {frame}")

    try:
        restart = load_checkpoint(Path(spec["restart_path"])) if spec.get("restart_path") else None
        vtk = None
        if spec.get("vtk_dir"):
            from ..vtk import VtkSeries

            vtk = VtkSeries(Path(spec["vtk_dir"]), f"{config.name}-trial{spec['trial']}")
        result, solver = run_trial(config, spec["trial"], spec["threads"], on_frame=on_frame, restart=restart, vtk=vtk,
                                   compile_workers=workers, helpers=helpers)
        if spec.get("state_path"):
            frames = len(result.frames) + (restart["frames"] if restart else 0)
            time_ = result.start_time + len(result.frames) * config.dt
            save_state(Path(spec["state_path"]), state_with_checkpoint(
                solver.export(), solver.checkpoint(), config.model_dump(mode="json"), frames, time_))
    except Exception as exc:  # recorded as the trial's status; the sweep goes on
        if is_full(exc):
            _say(_full_said(exc))
            return False
        traceback.print_exc(file=sys.stderr)
        result = TrialResult(status=f"error: {type(exc).__name__}: {exc}".replace("\n", " "))
    finally:
        if helpers is not None:  # a trial that ended before it compiled ahead: its helpers go too
            helpers.close()
    result.fresh_process, result.peak_rss_scope = fresh, scope
    try:
        atomic_write_text(out_path, json.dumps(asdict(result)))
    except OSError as exc:  # atomic_write_text's DiskFull names out_path
        if is_full(exc):
            _say(_full_said(exc))
            return False
        raise
    return True


def serve(lines) -> int:
    """Run a trial for each ``SPEC<TAB>OUT`` line, each answered by ``done`` (or ``full PATH``)."""
    fresh = True
    for line in lines:
        spec, _, out = line.rstrip("\n").partition("\t")
        if not spec:
            continue
        _say("start")  # the parent now knows the trial reached a live worker
        if run_one(Path(spec), Path(out), fresh):
            _say("done")
        fresh = False
    return 0


def main(argv: list[str]) -> int:
    die_with_parent()
    if argv[:1] == ["--serve"]:
        return serve(sys.stdin)
    run_one(Path(argv[0]), Path(argv[1]), fresh=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
