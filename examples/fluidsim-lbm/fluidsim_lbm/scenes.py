"""A scene fluidsim does not ship: the decaying shear wave (what the ``fluidsim.scenes`` entry point names).

u = U sin(2 pi y), v = 0 in the periodic unit box is an exact solution of the Navier-Stokes
equations that decays as exp(-4 pi^2 nu t): every frame is compared with it. It runs on every
grid algorithm that models a periodic box (fluidsim's Eulerian and quadtree, and lbm).
"""
from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, FiniteFloat

from fluidsim.registry import Requirements, Scene, Variant


class ShearWaveParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    speed: FiniteFloat = Field(1.0, gt=0, description="the wave's peak speed U (box lengths per unit time)")


def exact(y: np.ndarray, time: float, viscosity: float, speed: float) -> np.ndarray:
    """The wave's u at heights y and ``time``."""
    return speed * math.exp(-4.0 * math.pi ** 2 * viscosity * time) * np.sin(2.0 * math.pi * y)


def _centres(side: int) -> np.ndarray:
    return (np.arange(side) + 0.5) / side


def _initial(params: ShearWaveParams, n: int, rng: np.random.Generator) -> dict:
    side = math.isqrt(n)
    u = np.repeat(exact(_centres(side), 0.0, 0.0, params.speed)[:, None], side, axis=1)  # [y, x]
    return {"u": u, "v": np.zeros_like(u)}


def _viscosity(solver) -> float | None:
    nu = getattr(solver, "viscosity", None)
    return float(nu) if isinstance(nu, (int, float)) else None


def _validation(params: ShearWaveParams, solver) -> str:
    nu = _viscosity(solver)
    if nu is None:
        return "none: the wave decays with the viscosity, and this solver has none set"
    return f"the exact decaying shear wave (viscosity {nu:g}, Re = {params.speed / nu:.4g})" if nu > 0 else \
        "the exact (inviscid: steady) shear wave"


def _metrics(state: dict, time: float, params: ShearWaveParams, solver) -> dict:
    """``shear_l2_velocity``: the velocity's L2 error relative to the exact wave's norm."""
    nu = _viscosity(solver)
    if nu is None:
        return {}
    side = state["u"].shape[0]
    ue = np.repeat(exact(_centres(side), time, nu, params.speed)[:, None], side, axis=1)
    norm = float(np.sqrt(np.sum(ue * ue)))
    diff = float(np.sqrt(np.sum((state["u"] - ue) ** 2 + state["v"] ** 2)))
    return {"shear_l2_velocity": diff / norm if norm > 0 else diff}


SCENE = Scene(
    name="shear_wave",
    description="a decaying sine shear wave in a periodic box, against its exact solution (plugin: fluidsim-lbm)",
    variants={"grid": Variant(ShearWaveParams, _initial, lambda p: Requirements(density=False, periodic=True),
                              metrics=_metrics, validation=_validation, error="shear_l2_velocity")},
)
