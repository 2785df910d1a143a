"""The registry of algorithms: one spec per algorithm, from which every table and branch reads
(the config's validator, the solvers, the scenes' families and capabilities, the frame's stages,
the report's theory, titles and colours). Numba-free: importing it compiles nothing.

A package outside fluidsim adds an algorithm through the ``fluidsim.algorithms`` entry point
(fluidsim/plugins.py), or by calling ``register`` with an AlgorithmSpec; its solver and stage
function are named by import path ("module:attribute") and loaded on demand.
"""
from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from .solvers.params import MEASURED_DEFAULTS, EulerianParams, QuadtreeParams, SPHParams


@dataclass(frozen=True)
class AlgorithmSpec:
    """What fluidsim knows of an algorithm."""

    name: str
    family: str
    """grid or particles: which variant of each scene it runs"""
    params: type
    """its pydantic parameter model (the config's ``solver:`` block)"""
    capabilities: frozenset[str]
    """the scene requirements it can model (density, sources, gravity, ...)"""
    solver: str
    """"module:Class" of its Solver (imports numba; loaded on demand)"""
    stages: str
    """"module:function" giving its frame's stage names from (params, requires)"""
    theory: tuple[str, str, float | None]
    """(f's name, the order, its log-log slope or None) of its time per frame against N"""
    title: str
    colour: str
    bytes_per_parcel: int = 800
    """an upper estimate of its state per parcel at float64 (fluidsim.memory refuses a run that
    cannot fit; the grids' float32 halves it)"""
    rules: str | None = None
    """"module:function" (config, solver params, requires) -> solver params: the algorithm's own
    defaults and refusals for a scene (raising config.ConfigError), or None"""
    default_origin: str = "the essay's"
    """where its parameters' defaults come from, where no measurement chose them (``fluidsim scenes``)"""
    kernels: tuple[str, ...] = ()
    """modules (or packages) holding its numba kernels outside fluidsim/kernels/: the kernel cache
    tag hashes their source, so a changed callee in them never loads stale machine code"""


REGISTRY: dict[str, AlgorithmSpec] = {}
"""name -> spec, in registration order."""


class UnknownAlgorithm(ValueError):
    pass


ON_MISS: list[Callable[[], object]] = []
"""Called, in order, when ``get`` meets a name not registered, before it gives up: fluidsim.plugins
adds its loader (a plugin imported before fluidsim registers then). A hook rather than an import,
so that this module imports nothing above it (the registry sits below plugins and scenes)."""


def register(spec: AlgorithmSpec) -> AlgorithmSpec:
    """Add (or replace) an algorithm."""
    if spec.family not in ("grid", "particles"):
        raise ValueError(f"{spec.name}: family must be grid or particles, got {spec.family!r}")
    REGISTRY[spec.name] = spec
    return spec


def get(name: str) -> AlgorithmSpec:
    """The spec of ``name``, or UnknownAlgorithm listing what is registered."""
    if name not in REGISTRY:  # a plugin imported before fluidsim registers now (fluidsim.plugins.PENDING)
        for hook in ON_MISS:
            hook()
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise UnknownAlgorithm(f"unknown algorithm {name!r}; registered: {', '.join(REGISTRY)}") from None


def default_origin(algorithm: str, key: str) -> str:
    """Why ``algorithm``'s ``key`` defaults to what it does: 'measured: ...' (solvers.params'
    MEASURED_DEFAULTS), or its spec's ``default_origin`` (the essay's, for the essay's four)."""
    found = MEASURED_DEFAULTS.get((algorithm, key))
    return f"measured: {found}" if found else REGISTRY[algorithm].default_origin


def load(path: str):
    """The object at "module:attribute"."""
    module, _, attribute = path.partition(":")
    return getattr(importlib.import_module(module), attribute)


class _View(Mapping):
    """A live mapping name -> one field of each registered spec (so a table read elsewhere sees
    algorithms registered after it was imported)."""

    def __init__(self, read: Callable[[AlgorithmSpec], Any]):
        self._read = read

    def __getitem__(self, name: str):
        return self._read(REGISTRY[name])

    def __iter__(self) -> Iterator[str]:
        return iter(list(REGISTRY))

    def __len__(self) -> int:
        return len(REGISTRY)


class _Names:
    """The registered names whose spec passes ``keep``, live (``in``, iteration, ``tuple()``)."""

    def __init__(self, keep: Callable[[AlgorithmSpec], bool]):
        self._keep = keep

    def __iter__(self) -> Iterator[str]:
        return iter([n for n, s in list(REGISTRY.items()) if self._keep(s)])

    def __contains__(self, name) -> bool:
        return name in REGISTRY and self._keep(REGISTRY[name])

    def __len__(self) -> int:
        return len(list(iter(self)))

    def __repr__(self) -> str:
        return repr(tuple(self))


PARAMS = _View(lambda s: s.params)
FAMILY = _View(lambda s: s.family)
CAPABILITIES = _View(lambda s: s.capabilities)
THEORY = _View(lambda s: s.theory)
TITLES = _View(lambda s: s.title)
COLOURS = _View(lambda s: s.colour)
GRID_ALGORITHMS = _Names(lambda s: s.family == "grid")
PARTICLE_ALGORITHMS = _Names(lambda s: s.family == "particles")

_GRID = frozenset({"density", "sources", "buoyancy", "sinks", "lid", "two_fluids", "periodic"})
_PARTICLES = frozenset({"gravity", "free_surface", "two_fluids", "obstacles", "periodic"})
for _spec in (
    AlgorithmSpec("eulerian", "grid", EulerianParams, _GRID | {"inflow", "obstacles"},
                  solver="fluidsim.solvers.eulerian:EulerianSolver", stages="fluidsim.solvers.stages:grid_stages",
                  theory=("n", "O(n)", 1.0), title="Eulerian (uniform grid)", colour="#1f77b4",
                  rules="fluidsim.solvers.rules:eulerian_rules", bytes_per_parcel=64),
    AlgorithmSpec("quadtree", "grid", QuadtreeParams, _GRID,
                  solver="fluidsim.solvers.quadtree:QuadtreeSolver", stages="fluidsim.solvers.stages:quadtree_stages",
                  theory=("n log n", "O(n log n)", None), title="Quadtree-optimised Eulerian", colour="#ff7f0e",
                  rules="fluidsim.solvers.rules:quadtree_rules", bytes_per_parcel=800),
    AlgorithmSpec("sph-brute", "particles", SPHParams, _PARTICLES,
                  solver="fluidsim.solvers.sph:BruteForceSPH", stages="fluidsim.solvers.stages:particle_stages",
                  theory=("n^2", "O(n^2)", 2.0), title="Lagrangian SPH (brute force)", colour="#d62728",
                  rules="fluidsim.solvers.rules:particle_rules", bytes_per_parcel=400),
    AlgorithmSpec("sph-grid", "particles", SPHParams, _PARTICLES,
                  solver="fluidsim.solvers.sph:LinkedCellSPH", stages="fluidsim.solvers.stages:particle_stages",
                  theory=("n", "O(n)", 1.0), title="Grid-optimised Lagrangian SPH", colour="#2ca02c",
                  rules="fluidsim.solvers.rules:particle_rules", bytes_per_parcel=700),
):
    register(_spec)
