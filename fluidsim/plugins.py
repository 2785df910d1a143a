"""Algorithms and scenes from packages installed beside fluidsim (numba-free).

A package adds them through entry points in its pyproject.toml::

    [project.entry-points."fluidsim.algorithms"]
    lbm = "fluidsim_lbm:ALGORITHM"        # an AlgorithmSpec

    [project.entry-points."fluidsim.scenes"]
    shear_wave = "fluidsim_lbm.scenes:SCENE"   # a Scene

An entry point may name a spec or scene, an iterable of them, or a function of no arguments
returning either. ``import fluidsim`` loads them all once (fluidsim/__init__.py), so the CLI, the
fresh process of every trial and every dask worker see the same registry. The module an entry
point names must not import numba or fluidsim's kernels: the parent of ``run`` and ``sweep``
never compiles, and the kernel cache tag (fluidsim.kernels.flags) is computed from the registry
as it stands once plugins are loaded. A plugin that fails to load is named on stderr and left
out; fluidsim itself goes on. ``FLUIDSIM_PLUGINS=0`` loads none (a run then records none).
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from importlib import metadata

from . import algorithms

GROUPS = ("fluidsim.algorithms", "fluidsim.scenes")


@dataclass(frozen=True)
class Plugin:
    """One entry point that was loaded: what it added, and the distribution it came from."""

    group: str
    entry_point: str
    value: str
    distribution: str
    version: str
    added: tuple[str, ...]


LOADED: list[Plugin] = []
FAILED: list[str] = []
PENDING: list[tuple[str, object]] = []
"""(group, entry point) whose module was still being imported when fluidsim loaded plugins: a
script that imports the plugin before fluidsim (``import fluidsim_lbm`` first) starts fluidsim's
import from inside the plugin's. Each later ``load()`` (config.validate calls it, algorithms.get
through its ON_MISS hook) registers them once their module is whole."""
_state = {"loaded": False}


def _items(obj):
    if callable(obj) and not isinstance(obj, type):
        obj = obj()
    if isinstance(obj, (list, tuple, set, frozenset)):
        return list(obj)
    return [obj]


def _add(group: str, obj) -> str:
    """Register one spec or scene under a name not yet taken (fluidsim's own included)."""
    if group == "fluidsim.algorithms":
        if not isinstance(obj, algorithms.AlgorithmSpec):
            raise TypeError(f"expected a fluidsim.algorithms.AlgorithmSpec, got {type(obj).__name__}")
        if obj.name in algorithms.REGISTRY:  # a run's algorithm must mean one thing: no plugin replaces another's
            raise ValueError(f"algorithm {obj.name!r} is already registered; give it another name")
        return algorithms.register(obj).name
    from .scenes import SCENES, Scene, register_scene

    if not isinstance(obj, Scene):
        raise TypeError(f"expected a fluidsim.scenes.Scene, got {type(obj).__name__}")
    if obj.name in SCENES:
        raise ValueError(f"scene {obj.name!r} is already registered; give it another name")
    return register_scene(obj).name


def _entry_points(group: str):
    return sorted(metadata.entry_points(group=group), key=lambda ep: ep.name)


def load_entry_points(group: str, entry_points) -> list[Plugin]:
    """Register what each of ``entry_points`` (of ``group``) names; a failure is named on
    stderr, kept in FAILED, and skipped. Returns the plugins loaded by this call."""
    loaded = []
    for ep in entry_points:
        module = sys.modules.get(ep.value.partition(":")[0].strip())
        if module is not None and getattr(getattr(module, "__spec__", None), "_initializing", False):
            PENDING.append((group, ep))  # its import is under way: register it on a later load()
            continue
        dist = getattr(ep, "dist", None)
        try:
            added = tuple(_add(group, obj) for obj in _items(ep.load()))
        except Exception as exc:  # a broken plugin must not break fluidsim: name it and go on
            line = f"fluidsim: plugin {ep.name!r} ({group} = {ep.value}) was not loaded: {type(exc).__name__}: {exc}"
            FAILED.append(line)
            print(line, file=sys.stderr)
            continue
        loaded.append(Plugin(group, ep.name, ep.value, dist.metadata["Name"] if dist else "",
                             dist.version if dist else "", added))
    LOADED.extend(loaded)
    return loaded


def load() -> list[Plugin]:
    """Load every installed plugin once; later calls register only those still PENDING."""
    if os.environ.get("FLUIDSIM_PLUGINS", "1") == "0":
        return LOADED
    if _state["loaded"]:  # one pass: an entry point still importing goes back on PENDING
        waiting = PENDING[:]
        PENDING.clear()
        for group, ep in waiting:
            load_entry_points(group, [ep])
        return LOADED
    _state["loaded"] = True
    for group in GROUPS:
        load_entry_points(group, _entry_points(group))
    return LOADED


algorithms.ON_MISS.append(load)  # the registry retries PENDING plugins on a miss without importing this module


def modules() -> tuple[str, ...]:
    """The top-level modules of the loaded plugins (what a dask worker must import alike)."""
    return tuple(sorted({p.value.partition(":")[0].split(".")[0] for p in LOADED}))


def provenance() -> list[dict]:
    """The loaded plugins as meta.json records them: group, entry point, distribution, version, what each added."""
    return [{"group": p.group, "entry_point": p.entry_point, "value": p.value, "distribution": p.distribution,
             "version": p.version, "added": list(p.added)} for p in LOADED]
