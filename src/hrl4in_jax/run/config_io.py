"""Frozen dataclass configs to and from plain dicts, and the dotted names of fields that differ.

The run folder keeps the resolved config as YAML so a resumed run can be checked against it.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, TypeVar

T = TypeVar("T")


def to_dict(config: Any) -> dict[str, Any]:
    """Nested plain dict of a dataclass config (tuples as lists), ready for YAML or JSON."""
    return _plain(dataclasses.asdict(config))


def from_dict(cls: type[T], data: dict[str, Any]) -> T:
    """Rebuilds a (nested) dataclass config; unknown keys are an error naming the field."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{unknown[0]}: not a field of {cls.__name__}")
    kwargs = {name: _build(hints[name], value) for name, value in data.items()}
    return cls(**kwargs)


def differing_fields(a: Any, b: Any, prefix: str = "") -> list[tuple[str, Any, Any]]:
    """`(dotted name, value in a, value in b)` for every leaf field where two configs differ."""
    out = []
    for field in dataclasses.fields(a):
        name = prefix + field.name
        va, vb = getattr(a, field.name), getattr(b, field.name)
        if dataclasses.is_dataclass(va) and dataclasses.is_dataclass(vb):
            out += differing_fields(va, vb, name + ".")
        elif va != vb:
            out.append((name, va, vb))
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _build(hint: Any, value: Any) -> Any:
    if dataclasses.is_dataclass(hint) and isinstance(value, dict):
        return from_dict(hint, value)
    origin = typing.get_origin(hint)
    if origin is tuple and isinstance(value, list):
        return tuple(value)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(hint):
            if dataclasses.is_dataclass(arg) and isinstance(value, dict):
                return from_dict(arg, value)
            if typing.get_origin(arg) is tuple and isinstance(value, list):
                return tuple(value)
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value
