"""The registry: what fluidsim knows of each algorithm and scene, and nothing else.

A leaf: it imports nothing of fluidsim and never imports a home. Every algorithm and scene is
registered here the same way, through the ``fluidsim.algorithms`` and ``fluidsim.scenes`` entry
points: fluidsim's own four algorithms and its scenes (its pyproject.toml) first, then those of
packages installed beside it (fluidsim/plugins.py). They are read in on the first read of the
registry (``get``, a view, ``SCENES``), not when a module is imported, so a package that imports
fluidsim while its own import is under way is whole by the time it is read.

An algorithm's home (fluidsim/algorithms/<name>/, or a plugin's package) puts its own classes and
functions into its spec: its parameter model, its frame's stage names, its config rules. Only
its solver, which imports numba, is named by "module:Class" and imported on demand.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

# ---------------------------------------------------------------------------- algorithms


@dataclass(frozen=True)
class AlgorithmSpec:
    """What fluidsim knows of an algorithm (numba-free: building one compiles nothing)."""

    name: str
    family: str
    """grid or particles: which variant of each scene it runs"""
    params: type
    """its pydantic parameter model (the config's ``solver:`` block)"""
    capabilities: frozenset[str]
    """the scene requirements it can model (density, sources, gravity, ...)"""
    solver: str
    """"module:callable" of its Solver class, or of a function that builds one from the same
    arguments (imports numba; imported only when a trial builds one)"""
    stages: Callable[[Any, Any], list[str]]
    """(params, requires) -> its frame's stage names, in order (the list ``fluidsim scenes`` shows
    is the list the solver runs)"""
    theory: tuple[str, str, float | None]
    """(f's name, the order, its log-log slope or None) of its time per frame against N"""
    title: str
    colour: str
    bytes_per_parcel: int = 800
    """an upper estimate of its state per parcel at float64 (fluidsim.memory refuses a run that
    cannot fit; the grids' float32 halves it)"""
    rules: Callable[[Any, Any, Any], Any] | None = None
    """(config, solver params, requires) -> solver params: the algorithm's own defaults and
    refusals for a scene (raising fluidsim.strict.ConfigError), or None"""
    scene_defaults: Callable[[Any], Mapping[str, Any]] | None = None
    """requires -> the solver defaults this scene changes (e.g. SPH's formulation), filled into
    the config's ``solver:`` block where it does not set them, before the block is validated (so
    a knob of the scene's default is accepted as it would be had the config named it), or None"""
    default_origin: str = "the essay's"
    """where its parameters' defaults come from, where no measurement chose them (``fluidsim scenes``)"""
    measured: Mapping[str, str] = field(default_factory=dict)
    """parameter -> the measurement that chose its default (``fluidsim scenes``, docs/config.md)"""
    kernels: tuple[str, ...] = ()
    """modules (or packages) holding its numba kernels outside fluidsim/kernels/: the kernel cache
    tag hashes their source, so a changed callee in them never loads stale machine code"""
    warm_n: Callable[[Any], int] | None = None
    """(solver params) -> n of the tiny scene a warm-up runs (None: 16, a 4 x 4 grid)"""


class UnknownAlgorithm(ValueError):
    pass


_ALGORITHMS: dict[str, AlgorithmSpec] = {}
_SCENES: dict[str, Any] = {}
_FILL: list[Callable[[], object]] = []
"""The loader fluidsim/__init__.py hands in (fluidsim.plugins.load_plugins), called once, on the
first read or the first registration: a hook, not an import, so that this module imports nothing
above it."""


def fill_with(loader: Callable[[], object]) -> None:
    """Have ``loader`` register the entry points' algorithms and scenes on the first read."""
    _FILL.append(loader)


def _filled() -> None:
    while _FILL:  # popped before it runs: a read during the loading itself sees what is there
        loader = _FILL.pop()
        try:
            loader()
        except BaseException:  # fluidsim's own failed to load: no half registry; the next read raises again
            _ALGORITHMS.clear()
            _SCENES.clear()
            _FILL.append(loader)
            raise


def register(spec: AlgorithmSpec) -> AlgorithmSpec:
    """Add an algorithm under a name not yet taken (the entry points' are read in first, so that
    fluidsim's own always keep their names)."""
    _filled()
    if not isinstance(spec, AlgorithmSpec):
        raise TypeError(f"expected a fluidsim.registry.AlgorithmSpec, got {type(spec).__name__}")
    if spec.family not in ("grid", "particles"):
        raise ValueError(f"{spec.name}: family must be grid or particles, got {spec.family!r}")
    if spec.name in _ALGORITHMS:  # a run's algorithm must mean one thing: nothing replaces another's
        raise ValueError(f"algorithm {spec.name!r} is already registered; give it another name")
    _ALGORITHMS[spec.name] = spec
    return spec


def unregister(name: str) -> AlgorithmSpec:
    """Remove an algorithm (a test's, or a session's own spec once it is done with it)."""
    return _ALGORITHMS.pop(name)


def get(name: str) -> AlgorithmSpec:
    """The spec of ``name``, or UnknownAlgorithm listing what is registered."""
    _filled()
    try:
        return _ALGORITHMS[name]
    except (KeyError, TypeError):
        raise UnknownAlgorithm(f"unknown algorithm {name!r}; registered: {', '.join(_ALGORITHMS)}") from None


def warm_size(algorithm: str, params) -> int:
    """n of the tiny scene a warm-up (or a cache priming) runs for ``algorithm`` with these
    solver params: its spec's ``warm_n``, else 16 (a 4 x 4 grid)."""
    warm_n = get(algorithm).warm_n
    return 16 if warm_n is None else warm_n(params)


def default_origin(algorithm: str, key: str) -> str:
    """Why ``algorithm``'s ``key`` defaults to what it does: 'measured: ...' (its spec's
    ``measured``), or its spec's ``default_origin`` (the essay's, for the essay's four)."""
    spec = get(algorithm)
    found = spec.measured.get(key)
    return f"measured: {found}" if found else spec.default_origin


class _Live(Mapping):
    """A live, read-only mapping name -> ``read(entry)`` over one of the registry's dicts (a table
    read elsewhere sees what was registered after it was imported)."""

    def __init__(self, entries: dict, read: Callable[[Any], Any] = lambda entry: entry):
        self._entries, self._read = entries, read

    def __getitem__(self, name: str):
        _filled()
        return self._read(self._entries[name])

    def __iter__(self) -> Iterator[str]:
        _filled()
        return iter(list(self._entries))

    def __len__(self) -> int:
        _filled()
        return len(self._entries)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({list(self)})"


class _Names:
    """The registered algorithm names whose spec passes ``keep``, live (``in``, iteration, ``tuple()``)."""

    def __init__(self, keep: Callable[[AlgorithmSpec], bool]):
        self._keep = keep

    def __iter__(self) -> Iterator[str]:
        _filled()
        return iter([n for n, s in list(_ALGORITHMS.items()) if self._keep(s)])

    def __contains__(self, name) -> bool:
        _filled()
        return name in _ALGORITHMS and self._keep(_ALGORITHMS[name])

    def __len__(self) -> int:
        return len(list(iter(self)))

    def __repr__(self) -> str:
        return repr(tuple(self))


ALGORITHMS = _Live(_ALGORITHMS)
"""name -> AlgorithmSpec, in registration order."""
PARAMS = _Live(_ALGORITHMS, lambda s: s.params)
FAMILY = _Live(_ALGORITHMS, lambda s: s.family)
CAPABILITIES = _Live(_ALGORITHMS, lambda s: s.capabilities)
THEORY = _Live(_ALGORITHMS, lambda s: s.theory)
TITLES = _Live(_ALGORITHMS, lambda s: s.title)
COLOURS = _Live(_ALGORITHMS, lambda s: s.colour)
GRID_ALGORITHMS = _Names(lambda s: s.family == "grid")
PARTICLE_ALGORITHMS = _Names(lambda s: s.family == "particles")


def stage_names(algorithm: str, params, requires: "Requirements") -> list[str]:
    """The ordered stage names of one frame of ``algorithm`` on a scene with ``requires``."""
    return get(algorithm).stages(params, requires)


def scene_solver_defaults(algorithm: str, requires: "Requirements") -> dict:
    """The solver defaults a scene with ``requires`` sets for ``algorithm`` (its spec's
    ``scene_defaults``), which a config's own ``solver:`` keys override; {} where it sets none."""
    hook = get(algorithm).scene_defaults
    return dict(hook(requires)) if hook else {}


def kernel_modules() -> tuple[str, ...]:
    """Every kernel module the registered algorithms name (``AlgorithmSpec.kernels``)."""
    return tuple(m for spec in ALGORITHMS.values() for m in spec.kernels)


# ---------------------------------------------------------------------------- scenes


@dataclass(frozen=True)
class Requirements:
    """What a scene needs a solver to model. Each solver builds its frame from this and its own
    parameters (zero viscosity or diffusion: no diffusion solve), never more (``fluidsim scenes``)."""

    density: bool = True
    """a density (dye) field carried by the flow: else no density stages"""
    sources: bool = False
    """density or momentum added inside a region every frame (Stam's add_source)"""
    gravity: bool = False
    """a body force on every parcel"""
    buoyancy: bool = False
    """an upward force on the fluid in proportion to its density (grids)"""
    sinks: bool = False
    """density removed inside a region every frame (grids)"""
    lid: bool = False
    """a moving lid (the top wall slides at unit speed) and no-slip walls"""
    inflow: bool = False
    """a channel: fluid flows in at unit speed through the west wall and out through the east"""
    free_surface: bool = False
    """fluid with empty space around it (particles only)"""
    two_fluids: bool = False
    """two fluids told apart (grids: a second dye, the second fluid's share of the density;
    particles: a fluid id per particle)"""
    periodic: bool = False
    """a periodic box: what leaves one side enters through the opposite one (no walls)"""
    obstacles: tuple[tuple[float, float, float], ...] = ()
    """solid circles (x, y, radius) the fluid flows around (particles: collisions with the shape)"""

    def words(self) -> list[str]:
        return [name.replace("_", " ") for name, value in self.__dict__.items() if value]


@dataclass(frozen=True)
class Variant:
    """A scene on one algorithm family: its parameters, initial state and requirements."""

    params: type
    """its pydantic parameter model (the config's ``scene_params:`` block)"""
    initial: Callable[[Any, int, Any], dict]
    """(params, n, a numpy Generator) -> the initial state"""
    requires: Callable[[Any], Requirements]
    metrics: Callable[[dict, float, Any, Any], dict] | None = None
    """errors of an exported state (at simulated time t, with the scene's and the solver's
    parameters) against published data or an exact solution (recorded per frame, untimed); {}
    where no reference matches the run"""
    profiles: Callable[[dict, Any, Any], list[dict]] | None = None
    """the final state's profiles beside the published data they are checked against, as rows
    (profile, position, value, published): written to profiles.csv, plotted by the report"""
    validation: Callable[[Any, Any], str] | None = None
    """one line naming what the metrics compare with for these scene and solver parameters,
    starting with 'none:' where nothing matches the run (then no metric is recorded)"""
    error: str | None = None
    """the metric (a key ``metrics`` returns) that is the run's error against its reference, the
    lower the better: the report's speed-against-accuracy tables read its last frame"""


@dataclass(frozen=True)
class Scene:
    """A scene: per algorithm family its parameters, initial state and requirements."""

    name: str
    description: str
    variants: dict[str, Variant]

    def algorithms(self) -> list[str]:
        return [a for a in FAMILY if self._why_not(a) is None]

    def _why_not(self, algorithm: str, params=None) -> str | None:
        """None if ``algorithm`` can run this scene (with ``params``), else the reason."""
        family = FAMILY[algorithm]
        variants = [self.variants[family]] if family in self.variants else list(self.variants.values())
        needs = set()
        for variant in variants:
            chosen = params if params is not None and family in self.variants else variant.params()
            needs |= {name for name, value in variant.requires(chosen).__dict__.items() if value}
        missing = sorted(w.replace("_", " ") for w in needs if w not in CAPABILITIES[algorithm])
        if missing:
            return f"it needs {', '.join(missing)}, which {algorithm} does not model"
        return None if family in self.variants else f"it has no {family} form"

    def refusal(self, algorithm: str, params=None) -> str:
        """Why ``algorithm`` cannot run this scene (one line), or '' if it can."""
        why = self._why_not(algorithm, params)
        if why is None:
            return ""
        return f"scene {self.name!r} cannot run on {algorithm!r}: {why}; it runs on: {', '.join(self.algorithms())}"

    def params_model(self, algorithm: str) -> type:
        return self.variants[FAMILY[algorithm]].params

    def requires(self, algorithm: str, params) -> Requirements:
        return self.variants[FAMILY[algorithm]].requires(params)

    def metrics(self, algorithm: str):
        """The scene's validation metrics on ``algorithm``'s exported state, or None."""
        return self.variants[FAMILY[algorithm]].metrics

    def profiles(self, algorithm: str):
        """The scene's final-state profiles against published data on ``algorithm``, or None."""
        return self.variants[FAMILY[algorithm]].profiles

    def validation(self, algorithm: str, params, solver) -> str:
        """What this run's metrics compare with ('none: ...' where no reference matches it), or ''
        where the scene has no validation."""
        check = self.variants[FAMILY[algorithm]].validation
        return check(params, solver) if check is not None else ""

    def initial(self, algorithm: str, params, n: int, seed: int) -> dict:
        """Initial state of this scene for ``algorithm`` with ``n`` parcels (every random draw
        from ``numpy.random.default_rng(seed)``)."""
        import numpy as np

        return self.variants[FAMILY[algorithm]].initial(params, n, np.random.default_rng(seed))


def register_scene(scene: Scene) -> Scene:
    """Add a scene under a name not yet taken (the entry points' are read in first)."""
    _filled()
    if not isinstance(scene, Scene):
        raise TypeError(f"expected a fluidsim.registry.Scene, got {type(scene).__name__}")
    if not scene.variants or not set(scene.variants) <= {"grid", "particles"}:
        raise ValueError(f"{scene.name}: a scene's variants are keyed grid and/or particles, got {sorted(scene.variants)}")
    if scene.name in _SCENES:
        raise ValueError(f"scene {scene.name!r} is already registered; give it another name")
    _SCENES[scene.name] = scene
    return scene


class UnknownScene(ValueError):
    pass


def get_scene(name: str) -> Scene:
    """The scene registered as ``name``, or UnknownScene listing what is registered."""
    _filled()
    try:
        return _SCENES[name]
    except (KeyError, TypeError):
        raise UnknownScene(f"unknown scene {name!r}; registered: {', '.join(_SCENES)}") from None


def unregister_scene(name: str) -> Scene:
    """Remove a scene (a test's, or a session's own once it is done with it)."""
    return _SCENES.pop(name)


SCENES = _Live(_SCENES)
"""name -> Scene, in registration order (the names used in configs)."""


def error_columns() -> tuple[str, ...]:
    """Every registered scene's error metric (``Variant.error``), in registration order."""
    names = [v.error for scene in SCENES.values() for v in scene.variants.values() if v.error]
    return tuple(dict.fromkeys(names))
