"""Generic, strict conversion between TOML tables and (frozen) dataclasses.

Unknown keys and wrong types raise :class:`ScenarioError` naming the key path, e.g.
``scenario.toml: swarm.alpha: expected a number, got 'high'``.

Enums are strings only here, at the boundary: a member is spelled by its lower-case name
with ``-`` for ``_`` (:func:`enum_to_toml`: ``VehicleModel.OTTER`` -> ``"otter"``,
``Formation.LINE_ABREAST`` -> ``"line-abreast"``), whatever its value, so an ``IntEnum``
whose values are kernel ids works like a string enum; :func:`enum_from_toml` is the inverse
and its error lists the allowed spellings. Fields whose names start with ``_`` and fields
declared ``init=False`` or with ``metadata={"toml": False}`` are internal: never read from
or written to TOML, nor listed as known keys.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from typing import Any, Union

from usvswarm.errors import ScenarioError


def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _convert(value: Any, tp, path: str, where: str):
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _convert(value, a, path, where)
            except ScenarioError as exc:
                errors.append(str(exc))
        raise ScenarioError(errors[-1] if errors else f"{where}{path}: invalid value {value!r}")
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}{path}: expected a table, got {value!r}")
        return from_dict(tp, value, where=where, prefix=path + ".")
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return enum_from_toml(tp, value, f"{where}{path}")
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise ScenarioError(f"{where}{path}: expected true or false, got {value!r}")
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise ScenarioError(f"{where}{path}: expected an integer, got {value!r}")
    if tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            f = float(value)
            if f != f or f in (float("inf"), float("-inf")):
                raise ScenarioError(f"{where}{path}: expected a finite number, got {value!r}")
            return f
        raise ScenarioError(f"{where}{path}: expected a number, got {value!r}")
    if tp is str:
        if isinstance(value, str):
            return value
        raise ScenarioError(f"{where}{path}: expected a string, got {value!r}")
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ScenarioError(f"{where}{path}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{path}[{i}]", where) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ScenarioError(
                f"{where}{path}: expected a list of {len(args)} values, got {value!r}"
            )
        return tuple(_convert(v, a, f"{path}[{i}]", where) for i, (v, a) in enumerate(zip(value, args)))
    if origin is list:
        if not isinstance(value, (list, tuple)):
            raise ScenarioError(f"{where}{path}: expected a list, got {value!r}")
        return [_convert(v, args[0], f"{path}[{i}]", where) for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}{path}: expected a table, got {value!r}")
        return dict(value)
    raise ScenarioError(f"{where}{path}: unsupported type {_type_name(tp)}")  # pragma: no cover


def enum_to_toml(member: enum.Enum) -> str:
    """The TOML/CLI spelling of an enum member: lower-case name, ``-`` for ``_``."""
    return member.name.lower().replace("_", "-")


def enum_from_toml(cls: type[enum.Enum], value, where: str = ""):
    """The member of ``cls`` spelled ``value`` (see :func:`enum_to_toml`; case and ``-``/``_``
    do not matter); otherwise :class:`ScenarioError` naming ``where`` and the allowed values."""
    if isinstance(value, cls):
        return value
    if isinstance(value, str):
        key = value.strip().lower().replace("_", "-")
        for m in cls:
            if enum_to_toml(m) == key:
                return m
    names = [enum_to_toml(m) for m in cls]
    raise ScenarioError(f"{where}: expected one of {names}, got {value!r}")


def _toml_fields(cls) -> dict:
    """The fields of dataclass ``cls`` that TOML reads and writes (see module docstring)."""
    return {f.name: f for f in dataclasses.fields(cls)
            if f.init and not f.name.startswith("_") and f.metadata.get("toml", True)}


def from_dict(cls, data: dict, *, where: str = "", prefix: str = ""):
    """Build dataclass ``cls`` from ``data``, rejecting unknown keys and wrong types."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{where}{prefix.rstrip('.') or '<root>'}: expected a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = _toml_fields(cls)
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ScenarioError(
            f"{where}{prefix}{unknown[0]}: unknown key (known: {', '.join(sorted(fields))})"
        )
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _convert(value, hints[name], prefix + name, where)
    try:
        return cls(**kwargs)
    except (ScenarioError, TypeError, ValueError) as exc:
        # the dataclass's own check knows the value, not where it came from: add that (at
        # the root, a check across sections names its keys itself)
        label = prefix.rstrip(".")
        raise ScenarioError(f"{where}{label + ': ' if label else ''}{exc}") from None


def to_dict(obj) -> dict:
    """Dataclass -> plain TOML-able dict (enums by lower-case name, tuples as lists, None dropped;
    a non-finite float equal to its field's default, such as ``radio_range_m = inf``, left out:
    :func:`from_dict` accepts finite numbers only and gives the default back)."""
    out = {}
    for f in _toml_fields(type(obj)).values():
        v = getattr(obj, f.name)
        if isinstance(v, float) and not math.isfinite(v) and v == f.default:
            continue
        v = _plain(v)
        if v is not None:
            out[f.name] = v
    return out


def _plain(v):
    if dataclasses.is_dataclass(v):
        return to_dict(v)
    if isinstance(v, enum.Enum):
        return enum_to_toml(v)
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v
