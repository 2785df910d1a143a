"""Registered scenes: the initial state of a run and what the scene requires.

A scene turns (its validated parameters, the side of the grid, a seeded generator) into the
initial fields. Every draw comes from ``numpy.random.default_rng(seed)``, so a trial starts
from the same state on every machine.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, FiniteFloat, model_validator


class RandomParams(BaseModel):
    """The essay's scene (section 3.2): every cell's density and velocity drawn uniformly."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    density: tuple[FiniteFloat, FiniteFloat] = Field((0.0, 100.0), description="[low, high] of the uniform density draw")
    velocity: tuple[FiniteFloat, FiniteFloat] = Field(
        (-1.0, 1.0), description="[low, high] of each velocity component (domain lengths per unit time)")

    @model_validator(mode="after")
    def _ordered(self):
        for key in ("density", "velocity"):
            low, high = getattr(self, key)
            if low > high:
                raise ValueError(f"{key}: low {low} is above high {high}; write [low, high]")
        return self


def _random_grid(params: RandomParams, side: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    shape = (side, side)
    return {
        "density": rng.uniform(*params.density, size=shape),
        "u": rng.uniform(*params.velocity, size=shape),
        "v": rng.uniform(*params.velocity, size=shape),
    }


@dataclass(frozen=True)
class Scene:
    """A scene: its parameter model, what it requires, and its initial state per algorithm."""

    name: str
    description: str
    Params: type[BaseModel]
    requires: tuple[str, ...]
    builders: dict[str, Callable[[BaseModel, int, np.random.Generator], dict[str, np.ndarray]]]

    def initial(self, algorithm: str, params: BaseModel, side: int, seed: int) -> dict[str, np.ndarray]:
        """Initial fields of this scene for ``algorithm`` at ``side`` x ``side`` parcels."""
        return self.builders[algorithm](params, side, np.random.default_rng(seed))


SCENES: dict[str, Scene] = {
    "random": Scene(
        name="random",
        description="the essay's scene: uniform random density and velocity in every cell",
        Params=RandomParams,
        requires=("density", "velocity", "viscosity", "diffusion", "closed box"),
        builders={"eulerian": _random_grid},
    ),
}
"""Every scene, by the name used in configs."""
