"""Entry point of one trial's fresh process: ``python -m fluidsim.runner.worker SPEC OUT``.

SPEC is a JSON file {config, trial, threads, state_path, restart_path, vtk_dir}; OUT receives the TrialResult as
JSON, written atomically. Each finished frame prints ``frame K`` on stdout for the parent's
progress bar (after the frame's timer has stopped).
"""
from __future__ import annotations

import json
import sys
import traceback
from dataclasses import asdict
from pathlib import Path


def main(argv: list[str]) -> int:
    spec_path, out_path = Path(argv[0]), Path(argv[1])
    spec = json.loads(spec_path.read_text())
    from ..config import validate
    from ..results import atomic_write_text, load_checkpoint, save_state, state_with_checkpoint
    from .frames import run_trial
    from .trial import TrialResult

    config = validate(spec["config"])

    def on_frame(frame: int) -> None:
        print(f"frame {frame}", flush=True)

    try:
        restart = load_checkpoint(Path(spec["restart_path"])) if spec.get("restart_path") else None
        vtk = None
        if spec.get("vtk_dir"):
            from ..vtk import VtkSeries

            vtk = VtkSeries(Path(spec["vtk_dir"]), f"{config.name}-trial{spec['trial']}")
        result, solver = run_trial(config, spec["trial"], spec["threads"], on_frame=on_frame, restart=restart, vtk=vtk)
        if spec.get("state_path"):
            frames = len(result.frames) + (restart["frames"] if restart else 0)
            time = result.start_time + len(result.frames) * config.dt
            save_state(Path(spec["state_path"]), state_with_checkpoint(
                solver.export(), solver.checkpoint(), config.model_dump(mode="json"), frames, time))
    except Exception as exc:  # recorded as the trial's status; the sweep goes on
        traceback.print_exc(file=sys.stderr)
        result = TrialResult(status=f"error: {type(exc).__name__}: {exc}".replace("\n", " "))
    atomic_write_text(out_path, json.dumps(asdict(result)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
