"""The lattice-Boltzmann solver's parameters (the config's ``solver:`` block; no numba)."""
from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, FiniteFloat


class LBMParams(BaseModel):
    """D2Q9 with two-relaxation-time collisions (Ginzburg's TRT). A frame of dt runs as many
    lattice steps as keep the scene's reference speed (the lid's, or the largest initial speed)
    at ``mach`` lattice units, so the simulated time per frame is dt at every n."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    viscosity: FiniteFloat = Field(0.01, gt=0, description="kinematic viscosity (domain units^2/time); the cavity's "
                                                           "Re = 1 / viscosity (0.01: Ghia's Re = 100)")
    mach: FiniteFloat = Field(0.1, gt=0, le=0.3, description="the reference speed in lattice units (its ratio to "
                                                              "the lattice sound speed 1/sqrt(3) sets the compressibility error)")
    magic: FiniteFloat = Field(0.1875, gt=0, description="TRT's magic parameter Lambda (3/16: bounce-back walls exactly "
                                                         "half-way between nodes, at any viscosity)")
    dtype: Literal["float32", "float64"] = Field("float64", description="floating type of the distributions")
