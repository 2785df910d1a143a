"""Planning: a config's ``sweep:`` block expanded into validated points, and their trials.

``sweep:`` is a mapping of key -> list of values, expanded as a cartesian product (the last key
varies fastest), or a list of such mappings whose products are run one after another (so the
brute-force SPH can stop at a smaller n than the rest). Keys are config keys, dotted for nested
ones (``solver.iterations``); the key ``cases`` takes a list of partial configs, each merged over
the file's keys (so one sweep holds algorithms whose solver parameters differ). A ``--set`` of a
swept key fixes that key: the axis is dropped.

Every point is validated before any trial runs, so a bad point is a one-line error (exit 2)
with nothing written. This module never imports numba: trials run in worker processes.
"""
from __future__ import annotations

import copy
import itertools
import math
import re
from typing import Any

from ..config import RunConfig, apply_overrides, set_dotted, validate
from ..registry import GRID_ALGORITHMS, PARTICLE_ALGORITHMS
from ..strict import ConfigError

CASES = "cases"
_BARE = ("algorithm", "scene", "jit")  # keys whose value alone names the point


def _merge(base: dict[str, Any], patch: dict[str, Any]) -> dict[str, Any]:
    """``patch`` over ``base``, nested mappings merged key by key (copies; neither is changed)."""
    out = copy.deepcopy(base)
    for key, value in patch.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _token(key: str, value: Any) -> str:
    if key == CASES:  # a case is named by what it sets of its algorithm and scene
        named = [str(value[k]) for k in ("algorithm", "scene") if k in value] if isinstance(value, dict) else []
        text = "-".join(named) or "case"
    else:
        leaf = key.split(".")[-1]
        text = str(value) if leaf in _BARE else f"{leaf}{value}"
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text)


def _blocks(sweep: Any) -> list[dict[str, Any]]:
    if sweep in (None, {}, []):
        return [{}]
    blocks = sweep if isinstance(sweep, list) else [sweep]
    for k, block in enumerate(blocks):
        if not isinstance(block, dict):
            where = f"sweep[{k}]" if isinstance(sweep, list) else "sweep"
            raise ConfigError(f"{where}: expected a mapping of key -> list of values, got {type(block).__name__}")
    return blocks


def _axes(block: dict[str, Any], where: str, fixed: set[str]) -> list[tuple[str, list[Any]]]:
    axes = []
    for key, values in block.items():
        if key in fixed:
            continue
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}.{key}: expected a non-empty list of values, e.g. {key}: [1024, 4096]")
        if key == CASES and not all(isinstance(case, dict) for case in values):
            raise ConfigError(f"{where}.cases: every case must be a mapping of config keys, e.g. - {{algorithm: eulerian}}")
        if key == "sweep" or key.startswith("sweep."):
            raise ConfigError(f"{where}.{key}: a sweep cannot sweep its own sweep: block")
        axes.append((key, values))
    return axes


def expand(data: dict[str, Any], overrides: list[str] | tuple[str, ...] = ()) -> list[RunConfig]:
    """The validated points of a sweep file's mapping (one point if it has no ``sweep:``).

    Each point's ``name`` is the file's name plus one token per swept key (``essay-eulerian-n1024``);
    names are unique. Raises ConfigError naming the point and the field.
    """
    data = apply_overrides(data, overrides)
    fixed = {item.partition("=")[0].strip() for item in overrides}
    point_overrides = [item for item in overrides if not item.partition("=")[0].strip().startswith("sweep")]
    sweep = data.pop("sweep", None)
    data.pop("reference", None)  # see reference_of
    blocks = _blocks(sweep)
    name = str(data.get("name", "sweep"))
    points: list[RunConfig] = []
    refused: list[str] = []
    seen: dict[str, int] = {}
    for b, block in enumerate(blocks):
        where = f"sweep[{b}]" if isinstance(sweep, list) else "sweep"
        axes = _axes(block, where, fixed)
        for combo in itertools.product(*(values for _, values in axes)):
            point, tokens = copy.deepcopy(data), [name]
            for (key, _), value in zip(axes, combo):
                point = _merge(point, value) if key == CASES else set_dotted(point, key, copy.deepcopy(value))
                tokens.append(_token(key, value))
            point = apply_overrides(point, point_overrides)  # --set wins over cases too
            point["name"] = "-".join(tokens)
            seen[point["name"]] = seen.get(point["name"], 0) + 1
            if seen[point["name"]] > 1:
                point["name"] += f"-{seen[point['name']]}"
            try:
                points.append(validate(point))
            except ConfigError as exc:  # every point is checked, so that one refusal names them all
                label = ", ".join(f"{key}={value.get('algorithm', '...') if key == CASES else value}"
                                  for (key, _), value in zip(axes, combo))
                refused.append(f"sweep point {len(points) + len(refused) + 1} ({label or 'base'}): {exc}")
    if refused:  # nothing runs: one line per refused point
        if len(refused) == 1:
            raise ConfigError(refused[0])
        raise ConfigError("\n".join([f"sweep: {len(refused)} of {len(points) + len(refused)} points refused, "
                                      "so nothing ran:", *refused]))
    return points


LABEL = re.compile(r"[a-z][a-z0-9_]*")
"""A reference's label: its runs.csv columns are ``reference_<label>_l2_density`` and so on."""


def references_of(data: dict[str, Any], overrides: list[str] | tuple[str, ...] = ()) -> dict[str, RunConfig]:
    """The sweep's reference runs by label ({} without ``reference:``), one trial each.

    ``reference:`` is a mapping of config keys (one reference, label ``""``: its columns are
    ``reference_l2_*``) or a list of such mappings, each with a ``label`` (columns
    ``reference_<label>_l2_*``). Its keys replace the file's (``solver:`` and ``scene_params:``
    whole, so a reference may be another algorithm)."""
    data = apply_overrides(data, overrides)
    patch = data.pop("reference", None)
    data.pop("sweep", None)
    if not patch:
        return {}
    name = data.get("name", "sweep")
    if isinstance(patch, dict):
        patches = [("", "reference", patch)]
    elif isinstance(patch, list) and all(isinstance(item, dict) for item in patch):
        patches, seen = [], set()
        for k, item in enumerate(patch):
            label = item.get("label")
            if not isinstance(label, str) or not LABEL.fullmatch(label):
                raise ConfigError(f"reference[{k}].label: every reference of a list needs a label of lower-case "
                                  "letters, digits and _ (its runs.csv columns are reference_<label>_l2_*), "
                                  "e.g. label: converged")
            if label in seen:
                raise ConfigError(f"reference[{k}].label: {label!r} names two references; give each its own label")
            seen.add(label)
            patches.append((label, f"reference[{k}]", {key: value for key, value in item.items() if key != "label"}))
    else:
        raise ConfigError("reference: expected a mapping of config keys, e.g. reference: {n: 65536, solver: "
                          "{iterations: 100}}, or a list of them, each with a label")
    out = {}
    for label, where, keys in patches:
        point = {**copy.deepcopy(data), **copy.deepcopy(keys)}
        point.update(name=f"{name}-reference" + (f"-{label}" if label else ""), trials=1)
        try:
            out[label] = validate(point)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None
    return out


def compares(point: RunConfig, reference: RunConfig) -> bool:
    """Whether a sweep compares ``point`` with ``reference``: a reference is another run of its
    own scene, so a sweep over several scenes compares each point only with its scene's references
    (the others record nothing for it)."""
    return point.scene == reference.scene


def check_reference(references: dict[str, RunConfig], points: list[RunConfig]) -> None:
    """ConfigError unless every point compares with every reference of its scene: grid fields
    with a grid run's, particles with a particle run's; and unless each reference has a point."""
    for label, reference in references.items():
        where = f"reference ({label})" if label else "reference"
        mine = [point for point in points if compares(point, reference)]
        if points and not mine:
            raise ConfigError(f"{where}: it runs scene {reference.scene!r}, which no point of the sweep runs; "
                              "set the reference's scene: to one the sweep runs")
        for point in mine:
            if (point.algorithm in GRID_ALGORITHMS) != (reference.algorithm in GRID_ALGORITHMS):
                kind = "grid" if point.algorithm in GRID_ALGORITHMS else "particle"
                choices = " or ".join(GRID_ALGORITHMS if point.algorithm in GRID_ALGORITHMS else PARTICLE_ALGORITHMS)
                raise ConfigError(f"{where}: {point.name} is a {kind} run and compares only with a {kind} run; "
                                  f"use algorithm: {choices}")
            side, ref_side = math.isqrt(point.n), math.isqrt(reference.n)
            if point.algorithm in GRID_ALGORITHMS and ref_side % side:
                raise ConfigError(f"{where}: n: its grid ({ref_side}^2) is not a multiple of {point.name}'s "
                                  f"({side}^2), so the reference cannot be averaged onto it; use n: "
                                  f"{(side * max(1, round(ref_side / side))) ** 2} (a side that is a multiple "
                                  f"of {side})")


def select(points: list[RunConfig], only: list[str] | tuple[str, ...]) -> list[RunConfig]:
    """The points whose config has every ``key=value`` of ``only`` (dotted keys; values are YAML)."""
    import yaml

    wanted = []
    for item in only:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--only: expected key=value (e.g. --only algorithm=eulerian), got {item!r}")
        wanted.append((key.strip().split("."), yaml.safe_load(text), text.strip()))

    def value_of(config: RunConfig, parts: list[str]):
        node: Any = config.model_dump(mode="json")
        for part in parts:
            node = node.get(part) if isinstance(node, dict) else None
        return node

    chosen = [p for p in points if all(value_of(p, parts) in (value, text) for parts, value, text in wanted)]
    if not chosen:
        raise ConfigError(f"--only: no point of the sweep has {', '.join(only)}")
    return chosen


def trials_of(points: list[RunConfig]) -> list[tuple[RunConfig, int]]:
    """The plan: every (point, trial), in order."""
    return [(config, trial) for config in points for trial in range(1, config.trials + 1)]
