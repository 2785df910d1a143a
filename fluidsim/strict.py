"""Strict types for every config model: a boolean is never read as a number, nor a number (or a
string) as a boolean (pydantic's lax mode takes ``n: true`` as 1 and ``flush_subnormals: 1`` as
true). A leaf: it imports nothing of fluidsim, so every model's module may use it."""
from __future__ import annotations

import types
import typing
from typing import Any

from pydantic import BaseModel, model_validator


def _kinds(annotation) -> set[str]:
    """What an annotation accepts: 'bool', 'number', 'other', and 'sequence:<kinds>' for a
    tuple or list of numbers (read through Annotated, Optional, unions and Literals)."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _kinds(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        return set().union(*(_kinds(a) for a in typing.get_args(annotation)))
    if origin is typing.Literal:
        values = typing.get_args(annotation)
        return {"bool" if isinstance(v, bool) else "number" if isinstance(v, (int, float)) else "other" for v in values}
    if origin in (tuple, list):
        inner = set().union(*(_kinds(a) for a in typing.get_args(annotation) if a is not Ellipsis)) or {"other"}
        return {"sequence:" + ",".join(sorted(inner))}
    if annotation is bool:
        return {"bool"}
    if annotation in (int, float):
        return {"number"}
    return {"other"}


class ConfigError(ValueError):
    """Bad input; ``str()`` is one line naming the field and the fix (the CLI prints it, exit 2).
    Here, at the bottom, so that an algorithm's own config rules (its home) raise it without
    importing fluidsim.config."""


class FieldRefusal(ValueError):
    """A value of the wrong kind for one field (config's one-line error names the field)."""

    def __init__(self, field: str, why: str):
        super().__init__(f"{field}: {why}")
        self.field, self.why = field, why


def _refusal(value: Any, kinds: set[str]) -> str | None:
    """Why ``value`` does not fit a field that accepts ``kinds``, or None."""
    if isinstance(value, bool):
        if "number" in kinds and "bool" not in kinds:
            return f"{str(value).lower()} is a boolean where a number belongs; write the number"
        return None
    text_allowed = "other" in kinds and isinstance(value, str)  # e.g. a Literal["auto"] beside the bool
    if "bool" in kinds and "number" not in kinds and value is not None and not text_allowed:
        return f"{value!r} is not a boolean; write true or false"
    for kind in kinds:
        if kind.startswith("sequence:") and isinstance(value, (list, tuple)):
            inner = set(kind.removeprefix("sequence:").split(","))
            for item in value:
                why = _refusal(item, inner)
                if why:
                    return why
    return None


class StrictModel(BaseModel):
    """A config model whose booleans and numbers are never taken for each other."""

    @model_validator(mode="before")
    @classmethod
    def _booleans_are_not_numbers(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for name, field in cls.model_fields.items():
                if name in data:
                    why = _refusal(data[name], _kinds(field.annotation))
                    if why:
                        raise FieldRefusal(name, why)
        return data
