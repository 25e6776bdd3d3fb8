"""Typed, validated configuration objects built from YAML.

Every section of a profile in ``config/*.yaml`` is a frozen dataclass. :func:`build`
turns a plain mapping into such a dataclass and rejects, with the dotted key named:

* unknown keys and missing required keys,
* values of the wrong type (``bool`` is never accepted for a number, ``int`` is accepted for ``float``),
* NaN or infinite floats,
* values outside the bounds declared with :func:`bounded`,
* whatever the dataclass's own ``__post_init__`` rejects by raising :class:`ConfigError`.

Example::

    @dataclass(frozen=True)
    class Antenna:
        max_gain_dbi: float = bounded(19.0, ge=0.0)
        beamwidth_deg: float = bounded(10.0, gt=0.0, le=180.0)

    antenna = build(Antenna, {"beamwidth_deg": 0}, "env.antenna")
    # ConfigError: env.antenna.beamwidth_deg: must be > 0.0, got 0
"""

from __future__ import annotations

import dataclasses
import math
import types
from pathlib import Path
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value is invalid; ``key`` is the dotted path of the offending entry."""

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}" if key else message)


def bounded(
    default: Any = dataclasses.MISSING,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    doc: str = "",
) -> Any:
    """A dataclass field with numeric bounds checked by :func:`build` (``doc`` documents units)."""
    bounds = {"gt": gt, "ge": ge, "lt": lt, "le": le}
    metadata = {"bounds": {k: v for k, v in bounds.items() if v is not None}, "doc": doc}
    if isinstance(default, (list, dict, set)):
        raise TypeError("use a tuple or a default_factory for mutable defaults")
    return dataclasses.field(default=default, metadata=metadata)


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping from ``path``; a missing file or a non-mapping top level is a ConfigError."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("", f"config file not found: {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError("", f"{path} is not valid YAML: {exc}") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError("", f"{path}: the top level must be a mapping, got {type(data).__name__}")
    return data


def load_section(path: str | Path, section: str, cls: type[T]) -> T:
    """Build the dataclass ``cls`` from the top-level key ``section`` of the YAML file ``path``.

    A missing section gives the dataclass defaults.
    """
    data = load_yaml(path)
    raw = data.get(section, {})
    return build(cls, raw if raw is not None else {}, section)


def build(cls: type[T], data: Any, key: str = "") -> T:
    """Validate ``data`` against the dataclass ``cls`` and return an instance (see module doc)."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    if isinstance(data, cls):
        return data
    if not isinstance(data, dict):
        raise ConfigError(key, f"expected a mapping for {cls.__name__}, got {_type_name(data)}")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(
            _join(key, str(unknown[0])),
            f"unknown key (known keys: {', '.join(sorted(fields))})",
        )
    values: dict[str, Any] = {}
    for name, field in fields.items():
        sub = _join(key, name)
        if name not in data:
            if field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
                raise ConfigError(sub, "required key is missing")
            continue
        value = _convert(hints[name], data[name], sub)
        _check_bounds(field, value, sub)
        values[name] = value
    try:
        return cls(**values)
    except ConfigError as exc:
        raise ConfigError(_join(key, exc.key), exc.message) from None


def replace(obj: T, key: str = "", **changes: Any) -> T:
    """Like :func:`dataclasses.replace`, but validated through :func:`build`."""
    data = to_dict(obj)
    data.update(changes)
    return build(type(obj), data, key)


def to_dict(obj: Any) -> Any:
    """Plain (YAML-ready) form of a config dataclass: tuples become lists."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (tuple, list)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


def _join(prefix: str, name: str) -> str:
    if not prefix:
        return name
    if not name:
        return prefix
    return f"{prefix}.{name}"


def _type_name(value: Any) -> str:
    return type(value).__name__


def _check_bounds(field: dataclasses.Field, value: Any, key: str) -> None:
    bounds = field.metadata.get("bounds", {}) if field.metadata else {}
    if not bounds:
        return
    items = value if isinstance(value, tuple) else (value,)
    for item in items:
        if not isinstance(item, (int, float)) or isinstance(item, bool):
            continue
        for op, limit in bounds.items():
            ok = {
                "gt": item > limit,
                "ge": item >= limit,
                "lt": item < limit,
                "le": item <= limit,
            }[op]
            if not ok:
                sym = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}[op]
                raise ConfigError(key, f"must be {sym} {limit}, got {item!r}")


def _convert(hint: Any, value: Any, key: str) -> Any:
    origin = get_origin(hint)
    if hint is Any:
        return value
    if origin in (Union, types.UnionType):
        args = get_args(hint)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(arg, value, key)
            except ConfigError as exc:
                errors.append(exc.message)
        raise ConfigError(key, " or ".join(errors))
    if origin is Literal:
        choices = get_args(hint)
        if value not in choices or isinstance(value, bool) != any(isinstance(c, bool) for c in choices):
            raise ConfigError(key, f"must be one of {list(choices)}, got {value!r}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(key, f"expected a list, got {_type_name(value)}")
        args = get_args(hint)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(key, f"expected {len(args)} items, got {len(value)}")
            items = [_convert(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True))]
        else:
            inner = args[0] if args else Any
            items = [_convert(inner, v, f"{key}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(key, f"expected a mapping, got {_type_name(value)}")
        kt, vt = get_args(hint) or (Any, Any)
        return {_convert(kt, k, key): _convert(vt, v, f"{key}.{k}") for k, v in value.items()}
    if dataclasses.is_dataclass(hint):
        return build(hint, value, key)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(key, f"expected true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(key, f"expected an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(key, f"expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(key, f"must be a finite number, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(key, f"expected a string, got {value!r}")
        return value
    if isinstance(hint, type):
        if not isinstance(value, hint):
            raise ConfigError(key, f"expected {hint.__name__}, got {value!r}")
        return value
    raise TypeError(f"unsupported config type {hint!r} at {key}")  # pragma: no cover - programming error


__all__ = [
    "ConfigError",
    "bounded",
    "build",
    "load_section",
    "load_yaml",
    "replace",
    "to_dict",
]
