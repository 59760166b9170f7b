"""Typed loading of YAML sections into frozen dataclasses, with errors that name the file and the field."""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from wmppi.config import ConfigError

__all__ = ["load_yaml", "from_mapping", "check"]


class _Loader(yaml.SafeLoader):
    """YAML 1.2 floats: ``1e4`` and ``1.0e-3`` are numbers (PyYAML's YAML 1.1 reads them as strings)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+][0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


def load_yaml(path: str | Path) -> dict:
    """Read a YAML mapping; a missing file or a syntax error raises :class:`ConfigError` naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        data = yaml.load(path.read_text(), Loader=_Loader)
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not valid YAML: {e}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: must hold a mapping at the top level, got {type(data).__name__}")
    return data


def check(condition: bool, source: str, field: str, why: str) -> None:
    """Raise :class:`ConfigError` ``"{source}: field '{field}': {why}"`` unless ``condition``."""
    if not condition:
        raise ConfigError(f"{source}: field '{field}': {why}")


def from_mapping(cls, data: Any, source: str, path: str = ""):
    """Build dataclass ``cls`` from ``data``, converting by the field annotations.

    Unknown keys, missing required fields and values of the wrong type raise :class:`ConfigError`
    naming ``source`` (the file) and the dotted field ``path``. Supported annotations: bool, int, float,
    str, ``tuple[float, ...]``, ``tuple[X, ...]`` of dataclasses, ``dict[str, X]``, ``X | None`` and
    nested dataclasses.
    """
    where = path or cls.__name__
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: field '{where}': must be a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    moved = getattr(cls, "MOVED_FIELDS", {})  # old name -> where the field is now, relative to ``path``
    for key in data:
        if key in moved:
            raise ConfigError(f"{source}: field '{_join(path, key)}': moved to {_join(path, moved[key])}")
        if key not in fields:
            raise ConfigError(f"{source}: field '{_join(path, key)}': unknown key (known: {', '.join(fields)})")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, f in fields.items():
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], source, _join(path, name))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{source}: field '{_join(path, name)}': missing")
    try:
        obj = cls(**kwargs)
    except ConfigError as e:
        raise ConfigError(f"{source}: {e}") from None
    validate = getattr(obj, "validate", None)
    if validate is not None:
        validate(source, path)
    return obj


def _join(path, key):
    return f"{path}.{key}" if path else str(key)


def _convert(hint, value, source, path):
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        hint = next(a for a in args if a is not type(None))
        return _convert(hint, value, source, path)
    if hint is Any:
        return value
    if dataclasses.is_dataclass(hint):
        return from_mapping(hint, value, source, path)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{source}: field '{path}': must be true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{source}: field '{path}': must be an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{source}: field '{path}': must be a finite number, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, (str, int)) or isinstance(value, bool):
            raise ConfigError(f"{source}: field '{path}': must be a string, got {value!r}")
        return str(value)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{source}: field '{path}': must be a list, got {value!r}")
        item = args[0]
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(item, v, source, f"{path}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{source}: field '{path}': must have {len(args)} entries, got {len(value)}")
        return tuple(_convert(a, v, source, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{source}: field '{path}': must be a mapping, got {value!r}")
        key_hint, item = args
        return {_convert(key_hint, k, source, path): _convert(item, v, source, _join(path, k))
                for k, v in value.items()}
    raise TypeError(f"from_mapping: unsupported annotation {hint!r} of {path}")
