"""Validated parameters of each algorithm (pydantic; no numba here, so configs load fast)."""
from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, FiniteFloat


class EulerianParams(BaseModel):
    """Stam's stable fluids on a uniform grid; defaults are the essay's (Ash 2006) settings."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    iterations: int = Field(10, ge=1, description="Gauss-Seidel sweeps per linear solve (essay: 10)")
    diffusion: FiniteFloat = Field(1e-4, ge=0, description="density diffusion coefficient (domain units^2/time)")
    viscosity: FiniteFloat = Field(1e-4, ge=0, description="kinematic viscosity (domain units^2/time)")
    dtype: Literal["float32", "float64"] = Field("float32", description="floating type of the state (Java float: float32)")
    ordering: Literal["lexicographic", "red-black"] = Field(
        "lexicographic", description="Gauss-Seidel sweep order; red-black vectorises and threads")


PARAMS: dict[str, type[BaseModel]] = {"eulerian": EulerianParams}
"""Parameter model of each algorithm, by the name used in configs."""
