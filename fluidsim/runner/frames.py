"""One trial, in the current process: scene -> solver -> frames -> rows.

Each frame is timed with ``time.perf_counter_ns()`` right around the update, as the essay
timed it with ``System.nanoTime()``; each stage is timed inside it. Numba's compile and
cache-load time that fell inside the frame is read from its events. Diagnostics and the
finiteness check run after the timer stops, and any JIT work they cause is kept out of the
next frame's figures.
"""
from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ..config import RunConfig
from ..diskfull import is_full
from ..kernels.fpmode import subnormal_share
from ..memory import peak_rss_bytes
from ..plugins import resolve
from ..registry import SCENES, get, warm_size
from .trial import TrialResult


def solver_class(algorithm: str):
    """The Solver subclass registered under ``algorithm``: its spec's "module:Class", imported
    in the trial process (a solver module imports numba; the registry never imports one)."""
    return resolve(get(algorithm).solver)


def build_solver(config: RunConfig, threads: int, n: int | None = None, seed: int | None = None):
    """The configured solver on the configured scene (optionally at another size or seed)."""
    scene = SCENES[config.scene]
    n = config.n if n is None else n
    params = config.scene_params_model()
    fields = scene.initial(config.algorithm, params, n, config.seed if seed is None else seed)
    return solver_class(config.algorithm)(fields, config.solver_params(), threads=threads,
                                          requires=scene.requires(config.algorithm, params))


def warm_up(config: RunConfig, threads: int) -> None:
    """Compile every kernel a frame uses by running one frame on a tiny copy of the scene.

    Kernel signatures depend on dtypes only, never on n, so 16 parcels compile them all (an
    algorithm's spec may ask for more, ``warm_n``: block leaves need 4 x 4 blocks).
    """
    solver = build_solver(config, threads, n=warm_size(config.algorithm, config.solver_params()))
    solver.exercise()
    solver.step(config.dt)
    solver.diagnostics()
    solver.is_finite()


def run_trial(config: RunConfig, trial: int, threads: int, on_frame: Callable[[int], None] | None = None,
              restart: dict | None = None, vtk=None, compile_workers: int = 1,
              helpers=None) -> tuple[TrialResult, object]:
    """Run ``config.frames`` frames; returns the result and the solver (for its final state).

    ``restart`` (``load_checkpoint``) continues a saved solver state; ``vtk`` (a VtkSeries)
    receives frame 0 and every frame, written after the frame's timer stopped. A cold trial
    keeps its kernel list (runner.ahead) and, with ``compile: parallel``, compiles what the list
    names in ``compile_workers`` processes before its set-up, timed as ``ahead_jit_ns``
    (``helpers``: ahead.start_helpers's, started before this process's imports, else started here).
    """
    from .timing import JitEvents

    jit_on = config.jit != "off"
    events = JitEvents() if jit_on else None
    take = events.take if events else (lambda: (0, 0))
    result = TrialResult()
    threads_before = flushed_before = listing = None
    try:
        if jit_on:
            import numba

            from ..kernels._jit import runtime_probe

            threads_before = numba.get_num_threads()
            numba.set_num_threads(threads)
            runtime_probe(np.zeros(1))  # numba's one-off runtime start-up, recorded as init_jit_ms
            if config.flush_subnormals:
                from ..kernels.fpmode import set_flush

                flushed_before = set_flush(True)
            result.init_jit_ns = take()[1]
        if config.jit == "cold":
            from .ahead import Listing, compile_ahead

            listing = Listing(config, threads)
            if config.compile == "parallel":
                start = time.perf_counter_ns()
                given, helpers = helpers, None  # compile_ahead closes them
                try:
                    result.compile, result.ahead = compile_ahead(listing, compile_workers, given)
                except Exception as exc:  # what did not compile ahead compiles where it is called
                    if is_full(exc):
                        raise
                    result.compile = f"serial: compiling ahead failed ({type(exc).__name__}: {exc})"[:300]
                result.ahead_jit_ns = time.perf_counter_ns() - start
                take()
            else:
                result.compile = "serial (compile: serial)"
        return _frames(config, trial, threads, on_frame, restart, vtk, result, take, jit_on)
    finally:  # the process as it was, whatever raised: a caller's (a test's, a notebook's) next run
        if listing is not None:
            listing.close()
        if helpers is not None:  # started, never told to go (the trial ended first)
            helpers.close()
        if events is not None:
            events.close()
        if flushed_before is not None:
            set_flush(flushed_before)
        if threads_before is not None:
            numba.set_num_threads(threads_before)


def _frames(config, trial, threads, on_frame, restart, vtk, result, take, jit_on):
    """run_trial's body, once the JIT runtime (and the flush mode) are set."""
    if config.jit == "warm":
        warm_up(config, threads)
        result.warm_jit_ns = take()[1]
    solver = build_solver(config, threads)
    solver.prepare(config.dt)  # what it measures before frame 1 (schedule: auto's probe), untimed
    time0, frame0 = 0.0, 0
    if restart is not None:
        solver.restore(restart["arrays"])
        time0, frame0 = restart["time"], restart["frames"]
    result.setup_jit_ns = take()[1]
    result.start_time = time0
    inflow = solver.mass_inflow()  # mass book-keeping: drift from the start's mass plus the sources'
    mass0 = solver.diagnostics()["mass"] if inflow is not None else None
    take()
    if vtk is not None:
        vtk.write(frame0, time0, solver.export())
        take()
    stages = solver.stages()
    result.stages = [name for name, _ in stages]
    result.choices = solver.choices()
    validation = SCENES[config.scene].metrics(config.algorithm)
    scene_params, solver_params = config.scene_params_model(), config.solver_params()
    dt = config.dt
    clock = time.perf_counter_ns
    try:
        for frame in range(1, config.frames + 1):
            stage_ns = dict.fromkeys(result.stages, 0)
            start = clock()
            solver.step(dt, stages, stage_ns, clock)
            elapsed = clock() - start
            compile_ns, jit_ns = take()
            finite = solver.is_finite()
            diagnostics = solver.diagnostics() if finite else {}
            if finite:
                diagnostics["subnormal_share"] = subnormal_share(solver.live_arrays())
            if finite and mass0 is not None:
                expected = mass0 + inflow * frame * dt
                drift = diagnostics["mass"] - expected
                diagnostics["mass_drift"] = drift / expected if expected > 0 else drift
            if finite and validation is not None:  # against published data, after the timer stopped
                diagnostics.update(validation(solver.export(), time0 + frame * dt, scene_params, solver_params))
            take()  # JIT work of the diagnostics belongs to no frame
            row = {
                "run": config.name, "algorithm": config.algorithm, "scene": config.scene, "n": config.n,
                "trial": trial, "frame": frame, "time_ns": elapsed, "compile_ns": compile_ns, "jit_ns": jit_ns,
                "warmup": jit_ns > 0, "parcels": solver.parcels(), "status": "ok" if finite else "unstable",
            }
            row.update({f"{name}_ns": ns for name, ns in stage_ns.items()})
            row.update(diagnostics)
            result.frames.append(row)
            if vtk is not None and finite:
                vtk.write(frame0 + frame, time0 + frame * dt, solver.export())
                take()
            if on_frame is not None:
                on_frame(frame)
            if not finite:
                reason = solver.explain_instability()
                result.status = f"unstable at frame {frame}: the state became non-finite (NaN or inf)" + (
                    f"; {reason}" if reason else "")
                break
    except Exception as exc:  # a kernel raised: keep the frames done, record why it stopped
        if is_full(exc):  # numba's cache found no space: the sweep stops, this is no result
            raise
        frame_no = len(result.frames) + 1
        result.status = f"error at frame {frame_no}: {type(exc).__name__}: {exc}".replace("\n", " ")
    profiles = SCENES[config.scene].profiles(config.algorithm)
    if profiles is not None and result.frames and result.status == "ok":  # untimed, after the last frame
        result.profiles = profiles(solver.export(), scene_params, solver_params)
    result.state_bytes = solver.nbytes()
    result.peak_rss_bytes = peak_rss_bytes()
    if jit_on and threads > 1:
        import numba

        try:
            result.threading_layer = numba.threading_layer()
        except ValueError:  # no parallel kernel ran
            result.threading_layer = ""
    return result, solver


