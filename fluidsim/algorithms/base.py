"""The seam every algorithm fills, and nothing else the runner may know about a solver.

A solver is built from a scene's initial fields, its validated parameters, the frame's time
step and the thread count. It exposes an ordered list of named stages (each one call into
kernels), ``substeps(dt)`` (how many times a frame runs them), ``step(dt)`` (all stages in
order, per substep), ``diagnostics()`` (floats computed outside the
timed part of a frame), ``is_finite()``, ``parcels()`` (the live count of fluid parcels),
``nbytes()`` (bytes of state arrays) and ``export()`` (the state as plain arrays).
"""
from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import ClassVar

import numpy as np

from ..registry import stage_names

Stage = tuple[str, Callable[[float], None]]


class Solver(ABC):
    """Base class of the four algorithms; see the module docstring for the contract."""

    name: ClassVar[str]
    SCALARS: ClassVar[tuple[str, ...]] = ()
    """Attributes besides the state arrays that a restart must restore (counts, flags)."""

    def _plan(self, params, requires) -> np.dtype:
        """Keep the parameters and the scene's requirements, and the frame's stage names built
        from them; returns the state's dtype (``self.ftype`` its scalar type)."""
        self.params, self.requires = params, requires
        self.names = stage_names(self.name, params, requires)
        dtype = np.dtype(params.dtype)
        self.ftype = dtype.type
        return dtype

    def stages(self) -> list[Stage]:
        """(name, callable(dt)) in the order one frame runs them: by default the method of each
        stage name ``_plan`` chose."""
        return [(name, getattr(self, name)) for name in self.names]

    def substeps(self, dt: float) -> tuple[int, float]:
        """(count, sub_dt): a frame of dt runs every stage ``count`` times with ``sub_dt``."""
        return 1, dt

    def step(self, dt: float, stages: list[Stage] | None = None, stage_ns: dict[str, int] | None = None,
             clock: Callable[[], int] = time.perf_counter_ns) -> None:
        """One frame: every stage in order, once per substep. The one frame loop: the runner
        passes the stage list it timed once and ``stage_ns``, which gains each stage's
        nanoseconds (``clock`` pairs around each call)."""
        count, sub_dt = self.substeps(dt)
        stages = self.stages() if stages is None else stages
        for _ in range(count):
            if stage_ns is None:
                for _, stage in stages:
                    stage(sub_dt)
            else:
                for name, stage in stages:
                    t0 = clock()
                    stage(sub_dt)
                    stage_ns[name] += clock() - t0

    def prepare(self, dt: float) -> None:
        """Anything the solver measures before its first frame (the runner calls it in the
        set-up, after the solver is built): ``schedule: auto``'s probe. Nothing by default."""

    def choices(self) -> dict:
        """What the solver chose for itself where a parameter said ``auto`` (recorded in
        meta.json and runs.csv as ``chosen.<key>``); none by default."""
        return {}

    def exercise(self) -> None:
        """Call every kernel a later frame may need that one frame on a tiny scene need not reach
        (``jit: warm`` compiles with it). Leaves the state as it was."""

    def mass_inflow(self) -> float | None:
        """Density mass the scene's sources add per unit time, so that the runner can book-keep
        the mass (``mass_drift``); None where the scene has no density, or sinks or an outflow
        remove an amount only the state decides."""
        return None

    def explain_instability(self) -> str:
        """Why the state may have blown up (e.g. a time step beyond the bound), or ''."""
        return ""

    @abstractmethod
    def diagnostics(self) -> dict[str, float]:
        """Physical diagnostics of the current state (never called inside a timed frame)."""

    @abstractmethod
    def is_finite(self) -> bool:
        """False once any state value is NaN or infinite."""

    @abstractmethod
    def parcels(self) -> int:
        """Number of live fluid parcels (cells, leaves or particles)."""

    @abstractmethod
    def state_arrays(self) -> dict[str, np.ndarray]:
        """Every array the solver keeps between frames, by name."""

    def live_arrays(self) -> list[np.ndarray]:
        """The arrays that hold the fluid's values now (for diagnostics over values, such as the
        share of subnormals): by default every state array."""
        return list(self.state_arrays().values())

    def checkpoint(self) -> dict[str, np.ndarray]:
        """Everything a restart needs to continue bit for bit: copies of the state arrays, and
        ``SCALARS`` as 0-d arrays under ``scalar.<name>``."""
        out = {name: np.array(array, copy=True) for name, array in self.state_arrays().items()}
        out.update({f"scalar.{name}": np.asarray(getattr(self, name)) for name in self.SCALARS})
        return out

    def restore(self, saved: dict[str, np.ndarray]) -> None:
        """Load a ``checkpoint()`` of a solver built from the same config (same shapes and dtypes)."""
        for name, array in self.state_arrays().items():
            value = saved[name]
            if value.shape != array.shape or value.dtype != array.dtype:
                raise ValueError(f"checkpoint array {name!r} is {value.dtype}{value.shape}, this solver's is "
                                 f"{array.dtype}{array.shape}")
            np.copyto(array, value)
        for name in self.SCALARS:
            setattr(self, name, saved[f"scalar.{name}"].item())

    def nbytes(self) -> int:
        """Bytes held by the state arrays."""
        return int(sum(a.nbytes for a in self.state_arrays().values()))

    @abstractmethod
    def export(self) -> dict[str, np.ndarray]:
        """The state as plain arrays with the names of DESIGN's results contract."""


def core_margin(side: int) -> int:
    """Cells left out next to each wall when a diagnostic reads only the core of the box: an
    eighth of the side, so the core is the same region at every resolution."""
    return max(1, side // 8)
