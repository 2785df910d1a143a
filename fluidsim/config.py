"""The YAML config: schema, loading, ``--set`` overrides, and one-line errors.

Precedence: ``--set key=value`` overrides > the YAML file > the defaults below.
Types are normalised here, once (``dt: 1`` becomes 1.0, solver defaults are filled in), so
kernels never meet an int where they compiled for a float.
"""
from __future__ import annotations

import math
import platform
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, FiniteFloat, ValidationError, field_validator

from .registry import ALGORITHMS, FAMILY, GRID_ALGORITHMS, PARAMS, SCENES, scene_solver_defaults
from .strict import ConfigError, FieldRefusal, StrictModel

JIT_MODES = ("cold", "cached", "warm", "off")

MAX_CONFIG_BYTES = 256 * 1024
"""A config is a few hundred bytes of YAML (the essay's whole sweep: 1.8 KiB); a larger file is
refused before it is parsed (a YAML file can expand without bound through aliases)."""


class _DuplicateKey(yaml.YAMLError):
    def __init__(self, key: str, line: int, first: int):
        super().__init__(f"key {key!r} at line {line} is written twice (first at line {first})")
        self.key, self.line, self.first = key, line, first


class _StrictLoader(yaml.SafeLoader):
    """YAML's safe loader, refusing a key written twice in one mapping (PyYAML keeps the last
    silently: `n: 1024` then `n: 4096` ran 4096). Merge keys (`<<: *base`) stay allowed, and a key
    written beside a merge overrides the merged one, as YAML says."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                line = key_node.start_mark.line + 1
                try:
                    if key in seen:
                        raise _DuplicateKey(str(key), line, seen[key])
                except TypeError:  # an unhashable key: the base loader says so
                    continue
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


class RunConfig(StrictModel):
    """One configuration: ``trials`` trials of ``frames`` frames of ``algorithm`` on ``scene``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]*$", description="run name; also the default results folder")
    algorithm: str = Field(description="a registered algorithm (fluidsim.algorithms: eulerian, quadtree, sph-brute, "
                                        "sph-grid, and any a plugin adds)")
    scene: str = Field("random", description="a registered scene (fluidsim.registry.SCENES)")
    n: int = Field(gt=0, description="fluid parcels: grid cells (a square number) or particles")
    frames: int = Field(10, ge=1, description="frames per trial (essay: 10)")
    trials: int = Field(3, ge=1, description="trials, each in a fresh process (essay: 3)")
    dt: FiniteFloat = Field(0.1, gt=0, description="time step per frame")
    seed: int = Field(0, ge=0, description="seed of the scene's random draws")
    jit: Literal[JIT_MODES] = Field("cold", description="cold | cached | warm | off")  # type: ignore[valid-type]
    compile: Literal["parallel", "serial"] = Field(
        "parallel", description="jit: cold: parallel (default) compiles the kernels the trial's kernel list names "
                                "in compile_workers processes before its set-up (fluidsim.runner.ahead); serial: "
                                "each kernel as it is first called, inside the set-up and frames (the essay's)")
    compile_workers: Annotated[int, Field(ge=1)] | Literal["auto"] = Field(
        "auto", description="processes that compile ahead; auto (default): the CPUs this process may use, shared "
                            "among the trials run at once")
    threads: Annotated[int, Field(ge=1)] | Literal["auto"] | None = Field(
        "auto", description="numba threads; auto (default): the CPUs this process may use (its affinity mask "
                                  "and cgroup quota), shared among the trials run at once; meta.json says which")
    timeout_s: FiniteFloat | None = Field(
        21600.0, gt=0, description="seconds a trial may take, compiling included (default 6 h); one past it is "
                                   "killed, recorded as timed out, and the sweep goes on (null: no limit)")
    flush_subnormals: bool = Field(False, description="flush subnormal floats to zero in every operation (x86 FTZ "
                                                      "and DAZ, as C's -ffast-math start-up), in every thread of the "
                                                      "trial; false: IEEE gradual underflow")
    solver: dict[str, Any] = Field(default_factory=dict, description="the algorithm's parameters")
    scene_params: dict[str, Any] = Field(default_factory=dict, description="the scene's parameters")
    sweep: dict[str, list[Any]] = Field(default_factory=dict, description="key -> list of values (fluidsim sweep)")
    reference: dict[str, Any] | list[dict[str, Any]] = Field(
        default_factory=dict, description="a sweep's reference run: config keys that replace the file's, or a list "
                                          "of them each with a label (fluidsim sweep)")

    @field_validator("algorithm", "scene")
    @classmethod
    def _registered(cls, value: str, info) -> str:
        """A registered algorithm or scene; the error lists them (a validator, not a Literal: a
        plugin adds names)."""
        names = ALGORITHMS if info.field_name == "algorithm" else SCENES
        if value not in names:
            raise ValueError(f"{value!r} is not a registered {info.field_name}; choose one of {', '.join(names)}")
        return value

    @field_validator("threads", mode="before")
    @classmethod
    def _threads(cls, value: Any) -> Any:
        """A count of threads, auto, or null (auto); anything else is refused in one line."""
        if value is None or value == "auto" or (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
            return value
        raise ValueError(f"expected a number of threads (1, 2, ...) or auto, got {value!r}")

    @field_validator("jit", mode="before")
    @classmethod
    def _yaml_off(cls, value: Any) -> Any:
        """YAML 1.1 reads a bare ``jit: off`` as false; that can only mean the JIT mode off."""
        return "off" if value is False else value

    @property
    def side(self) -> int:
        """Cells per side of a grid algorithm's square grid."""
        return math.isqrt(self.n)

    def solver_params(self):
        return PARAMS[self.algorithm](**self.solver)

    def scene_params_model(self):
        return SCENES[self.scene].params_model(self.algorithm)(**self.scene_params)


def _format_error(error: dict, prefix: str, model: type[BaseModel]) -> str:
    refusal = error.get("ctx", {}).get("error")
    if isinstance(refusal, FieldRefusal):  # a boolean for a number, or the reverse (fluidsim.strict)
        return f"{'.'.join(filter(None, [prefix, *map(str, error['loc']), refusal.field]))}: {refusal.why}"
    loc = [str(part) for part in error["loc"]]
    where = ".".join([prefix, *loc] if prefix else loc) or "config"
    if error["type"] == "extra_forbidden":
        allowed = ", ".join(model.model_fields)
        return f"{where}: unknown key; allowed keys here: {allowed}"
    if error["type"] == "missing":
        return f"{where}: required key is missing"
    message = error["msg"]
    message = message[0].lower() + message[1:]
    got = error.get("input")
    if error["type"] == "value_error":
        return f"{where}: {message.removeprefix('value error, ')}"
    return f"{where}: {message} (got {got!r})"


def _first_error(exc: ValidationError, prefix: str, model: type[BaseModel]) -> str:
    errors = exc.errors()
    fields = {tuple(_field_of(error, errors)) for error in errors}  # a union's members are one field's
    rest = f" (and {len(fields) - 1} more)" if len(fields) > 1 else ""
    first = errors[0]
    field = _field_of(first, errors)
    if field != first["loc"]:
        # a value that is none of a union's members (a literal such as auto, or a number): one line
        # for the field, the number's reason and the literal beside it
        members = [error for error in errors if error["loc"][:-1] == field]
        literal = next(str(error["loc"][-1]) for error in members if _is_literal(error))[len("literal["):-1]
        others = [error for error in members if not _is_literal(error)]
        if others:
            line = _format_error(dict(others[0], loc=field), prefix, model)
            got = f" (got {others[0].get('input')!r})"
            line = f"{line.removesuffix(got)}, or {literal}{got}" if line.endswith(got) else f"{line}, or {literal}"
            return line + rest
    return _format_error(first, prefix, model) + rest


def _is_literal(error: dict) -> bool:
    return bool(error["loc"]) and str(error["loc"][-1]).startswith("literal[")


def _field_of(error: dict, errors: list[dict]) -> tuple:
    """The field an error is about: its location, less the union member's tag where the field is
    a union with a literal member (pydantic reports one error per member)."""
    loc = tuple(error["loc"])
    if loc and any(_is_literal(other) and tuple(other["loc"][:-1]) == loc[:-1] for other in errors):
        return loc[:-1]
    return loc


def validate(data: dict[str, Any]) -> RunConfig:
    """A validated, type-normalised RunConfig from a plain mapping, or ConfigError."""
    try:
        config = RunConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_first_error(exc, "", RunConfig)) from None
    scene_def = SCENES[config.scene]
    if FAMILY[config.algorithm] not in scene_def.variants:
        raise ConfigError(f"scene: {scene_def.refusal(config.algorithm)}")
    scene_model = scene_def.params_model(config.algorithm)
    try:
        scene = scene_model.model_validate(config.scene_params)
    except ValidationError as exc:
        raise ConfigError(_first_error(exc, "scene_params", scene_model)) from None
    refusal = scene_def.refusal(config.algorithm, scene)
    if refusal:
        raise ConfigError(f"scene: {refusal}")
    requires = scene_def.requires(config.algorithm, scene)
    spec = ALGORITHMS[config.algorithm]
    # the scene's own defaults, as if the config had named them
    given = {**scene_solver_defaults(config.algorithm, requires), **config.solver}
    try:
        solver = PARAMS[config.algorithm].model_validate(given)
    except ValidationError as exc:
        raise ConfigError(_first_error(exc, "solver", PARAMS[config.algorithm])) from None
    rules = spec.rules
    if rules:  # the algorithm's own defaults and refusals for this scene (its home's rules module)
        solver = rules(config, solver, requires)
    if config.flush_subnormals and config.jit == "off":
        raise ConfigError("flush_subnormals: the flush is set by a compiled kernel; use jit: cold, cached or warm")
    if config.flush_subnormals and platform.machine().lower() not in ("x86_64", "amd64"):
        raise ConfigError(f"flush_subnormals: needs an x86-64 CPU (this is {platform.machine()}); use false")
    if (config.algorithm in GRID_ALGORITHMS or requires.periodic) and config.side ** 2 != config.n:
        side = config.side
        what = f"the {config.algorithm} grid" if config.algorithm in GRID_ALGORITHMS else \
            f"scene {config.scene!r} on particles (a square lattice in its periodic box)"
        raise ConfigError(
            f"n: {config.n} is not a square number; {what} needs n = side^2, "
            f"e.g. {max(side, 1) ** 2} ({max(side, 1)}^2) or {(side + 1) ** 2} ({side + 1}^2)")
    return config.model_copy(update={"solver": solver.model_dump(), "scene_params": scene.model_dump(mode="json")})


def apply_overrides(data: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """``key=value`` / ``solver.key=value`` overrides on a copy of ``data``; values are YAML."""
    data = dict(data)
    given: dict[str, str] = {}
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set: expected key=value (e.g. --set n=4096), got {item!r}")
        # each key once: a repeat (or a key inside one already set) would silently undo the other
        for earlier, was in given.items():
            if key.strip() == earlier or key.strip().startswith(earlier + ".") or earlier.startswith(key.strip() + "."):
                raise ConfigError(f"--set: {key.strip()} is set by both --set {was} and --set {item}; keep one")
        given[key.strip()] = item
        try:
            value = yaml.safe_load(text) if text.strip() else None
        except yaml.YAMLError:
            value = text
        data = set_dotted(data, key.strip(), value)
    return data


def set_dotted(data: dict[str, Any], key: str, value: Any) -> dict[str, Any]:
    """A copy of ``data`` with ``key`` (dotted for nested keys: ``solver.iterations``) set to
    ``value``; the mappings on the path are copied, a non-mapping on it is replaced."""
    data = dict(data)
    parts = key.split(".")
    node = data
    for part in parts[:-1]:
        child = node.get(part)
        child = dict(child) if isinstance(child, dict) else {}
        node[part] = child
        node = child
    node[parts[-1]] = value
    return data


def read_yaml(path: str | Path) -> dict[str, Any]:
    """The mapping in a YAML file, or ConfigError naming the file and the problem."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: config file not found; pass the path of a YAML file such as configs/essay-eulerian.yaml")
    size = path.stat().st_size
    if size > MAX_CONFIG_BYTES:
        raise ConfigError(f"{path}: {size:,} bytes is not a config (at most {MAX_CONFIG_BYTES // 1024} KiB of YAML); "
                          "pass a YAML file such as configs/essay-eulerian.yaml")
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                          "a config is a YAML text file such as configs/essay-eulerian.yaml") from None
    data = parse_yaml(text, path)
    data.setdefault("name", path.stem)
    return data


def parse_yaml(text: str, path: str | Path = "<config text>") -> dict[str, Any]:
    """The mapping in a config's YAML text, or ConfigError naming ``path`` (where the text came from)
    and the problem: a key written twice, bad YAML, not a mapping."""
    if len(text.encode("utf-8", "replace")) > MAX_CONFIG_BYTES:
        raise ConfigError(f"{path}: more than {MAX_CONFIG_BYTES // 1024} KiB of YAML is not a config")
    if "\x00" in text:
        raise ConfigError(f"{path}: holds NUL bytes, so it is not a text file; a config is a YAML text file such as "
                          "configs/essay-eulerian.yaml")
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (a SafeLoader)
    except _DuplicateKey as exc:
        raise ConfigError(f"{path}: line {exc.line}: key {exc.key!r} is written twice (first at line {exc.first}); "
                          "keep one") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}: not valid YAML{where}: {problem}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of keys (name, algorithm, n, ...), got {type(data).__name__}")
    return data


def load_config(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> RunConfig:
    """Read, override and validate a config file; every failure is a one-line ConfigError."""
    data = apply_overrides(read_yaml(path), overrides)
    try:
        return validate(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
