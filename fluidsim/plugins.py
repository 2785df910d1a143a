"""The plugin loader: every algorithm and scene, fluidsim's own and those of packages installed
beside it, read from entry points into the registry (fluidsim/registry.py). Numba-free.

A package adds them the way fluidsim adds its own (fluidsim's pyproject.toml)::

    [project.entry-points."fluidsim.algorithms"]
    lbm = "fluidsim_lbm:ALGORITHM"        # a fluidsim.registry.AlgorithmSpec

    [project.entry-points."fluidsim.scenes"]
    shear_wave = "fluidsim_lbm.scenes:SCENE"   # a fluidsim.registry.Scene

An entry point may name a spec or scene, an iterable of them, or a function of no arguments
returning either. fluidsim's own load first, in the order of their names, and keep their names:
a plugin that claims one is refused. The registry calls ``load_plugins`` once, on its first read,
so the CLI, the fresh process of every trial and every dask worker see the same registry. The
module an entry point names must not import numba or fluidsim's kernels: the parent of ``run``
and ``sweep`` never compiles. A plugin that fails to load is named on stderr and left out;
fluidsim itself goes on. ``FLUIDSIM_PLUGINS=0`` loads none but fluidsim's own (a run then records
no plugin).
"""
from __future__ import annotations

import dataclasses
import importlib
import os
import sys
from dataclasses import dataclass
from importlib import metadata

from . import registry

GROUPS = ("fluidsim.algorithms", "fluidsim.scenes")
OWN = "fluidsim-frames"
"""The distribution whose entry points are fluidsim's own (pyproject.toml's project name)."""


@dataclass(frozen=True)
class Plugin:
    """One third-party entry point that was loaded: what it added, and the distribution it came from."""

    group: str
    entry_point: str
    value: str
    distribution: str
    version: str
    added: tuple[str, ...]


LOADED: list[Plugin] = []
FAILED: list[str] = []


class NotInstalled(RuntimeError):
    """fluidsim's own entry points are missing: the package was not installed (or installed before them)."""


def _items(obj):
    if callable(obj) and not isinstance(obj, type):
        obj = obj()
    if isinstance(obj, (list, tuple, set, frozenset)):
        return list(obj)
    return [obj]


def resolve(path):
    """The object at an object path, "module:attribute" (a spec's solver, or a plugin's stages
    or rules given as a path), or ``path`` itself where it is already an object. The one
    resolver of object paths: the registry never imports a home, so what it names is imported
    here, by the loader or the trial process that needs it."""
    if not isinstance(path, str):
        return path
    module, _, attribute = path.partition(":")
    return getattr(importlib.import_module(module.strip()), attribute.strip())


def _add(group: str, obj) -> str:
    """Register one spec or scene under a name not yet taken (fluidsim's own included)."""
    if group == "fluidsim.algorithms":
        if isinstance(obj, registry.AlgorithmSpec) and (isinstance(obj.stages, str) or isinstance(obj.rules, str)):
            obj = dataclasses.replace(obj, stages=resolve(obj.stages), rules=resolve(obj.rules))
        return registry.register(obj).name
    return registry.register_scene(obj).name


def _own(ep) -> bool:
    """An entry point of fluidsim's own distribution (by its name, not by the module it names: a
    third-party package may name a module of its own under fluidsim.)."""
    dist = getattr(ep, "dist", None)
    return dist is not None and (dist.metadata["Name"] or "").lower() == OWN


def entry_points(group: str, own: bool) -> list:
    """The entry points of ``group``: fluidsim's own (``own``) or the others, in the order of their names."""
    return sorted((ep for ep in metadata.entry_points(group=group) if _own(ep) == own), key=lambda ep: ep.name)


def load_entry_points(group: str, found) -> list[Plugin]:
    """Register what each entry point of ``found`` (of ``group``) names; a failure is named on
    stderr, kept in FAILED, and skipped. Returns the plugins loaded by this call."""
    loaded = []
    for ep in found:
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


def load_own() -> None:
    """Register fluidsim's own algorithms and scenes from its entry points (an error of theirs is
    fluidsim's and raises)."""
    for group in GROUPS:
        found = entry_points(group, own=True)
        if not found:
            raise NotInstalled(f"fluidsim's own {group} entry points are not installed; install fluidsim "
                               "(`pip install -e .` in its checkout, or `make install`)")
        for ep in found:
            for obj in _items(ep.load()):
                _add(group, obj)


def load_plugins() -> list[Plugin]:
    """fluidsim's own algorithms and scenes, then every installed plugin's (unless
    FLUIDSIM_PLUGINS=0). The registry calls it once, on its first read."""
    load_own()
    if os.environ.get("FLUIDSIM_PLUGINS", "1") != "0":
        for group in GROUPS:
            load_entry_points(group, entry_points(group, own=False))
    return LOADED


def modules() -> tuple[str, ...]:
    """The top-level modules of the loaded plugins (what a dask worker must import alike)."""
    return tuple(sorted({p.value.partition(":")[0].split(".")[0] for p in LOADED}))


def provenance() -> list[dict]:
    """The loaded plugins as meta.json records them: group, entry point, distribution, version, what each added."""
    return [{"group": p.group, "entry_point": p.entry_point, "value": p.value, "distribution": p.distribution,
             "version": p.version, "added": list(p.added)} for p in LOADED]
