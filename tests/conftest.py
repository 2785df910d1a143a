import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def grid_coordinates(side: int) -> np.ndarray:
    """Cell-centre coordinates of an (side+2)^2 grid including boundary cells (unit domain)."""
    return (np.arange(side + 2) - 0.5) / side


@pytest.fixture(scope="session")
def worker_env():
    """Environment for subprocesses: the tests' numba cache, the repo importable."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env
