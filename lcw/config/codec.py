"""Settings made of frozen dataclasses, written to TOML and read back.

A settings object (an RHC's :class:`lcw.rhc.RHCSettings`, the HZD's :class:`lcw.baselines.hzd.HZDGains`) is
written as the fields that differ from its class's defaults: a scalar as a TOML value (``none`` for None,
``inf`` for infinity), a tuple of numbers as an array, a nested settings object as a table, a tuple of
settings objects (a list of parts) as an array of tables. A table whose class is not the field's default
one names it, ``type = "StepExtension"``; a class of one's own is named with its module,
``type = "my_package.parts:MyCheck"``. Reading fills every field a file leaves out with its default, then
runs each object's own range checks. A bad file gets a :class:`lcw.errors.ConfigError` that names the file
and the key (``supervisors[1].threshold``).
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import sys
import types
import typing
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from lcw.errors import ConfigError, LcwError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

KNOWN: dict[str, type] = {}
"""Settings classes by name, for ``type = "Name"`` (:func:`known`)."""


def known(*classes: type) -> None:
    """Make ``classes`` (and the settings classes their fields may hold) readable by their name alone."""
    for cls in classes:
        if not dataclasses.is_dataclass(cls) or cls.__name__ in KNOWN:
            continue
        KNOWN[cls.__name__] = cls
        for hint in typing.get_type_hints(cls).values():
            known(*dataclasses_of(hint))


def dataclasses_of(hint: Any) -> list[type]:
    """The dataclasses an annotation names (in unions and tuples)."""
    if isinstance(hint, type):
        return [hint] if dataclasses.is_dataclass(hint) else []
    return [c for arg in typing.get_args(hint) for c in dataclasses_of(arg)]


# ---------------------------------------------------------------------------------------- writing
def to_data(obj: Any, ref: Any = dataclasses.MISSING) -> dict[str, Any]:
    """The TOML data of the settings object ``obj``: the fields that differ from those of ``ref`` (the
    value it replaces: an object of its class, the field's default, or MISSING at the top, where its class's
    defaults are the reference), and its class's name where ``ref`` is not of its class."""
    cls = type(obj)
    data: dict[str, Any] = {}
    if ref is not dataclasses.MISSING and type(ref) is not cls:
        data["type"] = _name(cls)
    base = ref if type(ref) is cls else _defaults(cls)
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        default = dataclasses.MISSING if base is None else getattr(base, f.name)
        if default is not dataclasses.MISSING and _same(value, default):
            continue
        data[f.name] = _value(value, default)
    return data


def _defaults(cls: type) -> Any:
    try:
        return cls()
    except (LcwError, TypeError, ValueError):
        return None  # a class without defaults for every field: write every field


def _same(a: Any, b: Any) -> bool:
    try:
        return type(a) is type(b) and bool(a == b)
    except (ValueError, TypeError):
        return False


def _value(value: Any, ref: Any) -> Any:
    if value is None:
        return "none"
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_data(value, ref)
    if isinstance(value, tuple) and any(dataclasses.is_dataclass(v) for v in value):
        return [{"type": _name(type(v)), **to_data(v)} for v in value]
    if isinstance(value, tuple):
        return [_value(v, dataclasses.MISSING) for v in value]
    return value


def _name(cls: type) -> str:
    return cls.__name__ if KNOWN.get(cls.__name__) is cls else f"{cls.__module__}:{cls.__qualname__}"


def dumps(data: dict[str, Any], header: str = "") -> str:
    """TOML text of ``data`` (scalars, arrays of scalars, tables, arrays of tables), after the comment lines
    of ``header``."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    _table(data, [], lines)
    return "\n".join(lines).strip("\n") + "\n"


def _table(data: dict[str, Any], path: list[str], lines: list[str]) -> None:
    plain = {k: v for k, v in data.items() if not _is_table(v) and not _is_tables(v)}
    for key, value in plain.items():
        lines.append(f"{_key(key)} = {_scalar(value)}")
    for key, value in data.items():
        if _is_table(value):
            if not value or any(not _is_table(v) and not _is_tables(v) for v in value.values()):
                lines += ["", f"[{'.'.join(_key(k) for k in [*path, key])}]"]  # (else only its sub-tables)
            _table(value, [*path, key], lines)
        elif _is_tables(value):
            for item in value:
                lines += ["", f"[[{'.'.join(_key(k) for k in [*path, key])}]]"]
                _table(item, [*path, key], lines)


def _is_table(v: Any) -> bool:
    return isinstance(v, dict)


def _is_tables(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _key(key: str) -> str:
    return key if key.replace("_", "").replace("-", "").isalnum() else json.dumps(key)


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    raise ConfigError(f"cannot write {v!r} ({type(v).__name__}) to TOML")


# ---------------------------------------------------------------------------------------- reading
def loads(text: str, source: str = "settings") -> dict[str, Any]:
    """The data of TOML ``text`` (``source`` names it in errors)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not TOML: {exc}") from None


def from_data(cls: type, data: dict[str, Any], source: str = "settings", path: str = "") -> Any:
    """The settings object of class ``cls`` from TOML ``data`` (module doc); the defaults for what ``data``
    leaves out. Raises :class:`lcw.errors.ConfigError` naming ``source`` and the key."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: {path or 'the file'} must be a table of {cls.__name__}'s fields")
    data = dict(data)
    if "type" in data:
        named = _lookup(str(data.pop("type")), source, path)
        if not issubclass(named, cls) and cls is not object:
            raise ConfigError(f"{source}: {_where(path, 'type')}: {named.__name__} is not a {cls.__name__}")
        cls = named
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(
            f"{source}: {_where(path, unknown[0])}: {cls.__name__} has no field {unknown[0]!r}; "
            f"its fields: {', '.join(fields)}"
        )
    hints = typing.get_type_hints(cls)
    base = _defaults(cls)
    kwargs = {}
    for name, value in data.items():
        ref = getattr(base, name, None) if base is not None else None
        kwargs[name] = _read(hints[name], value, ref, source, _where(path, name))
    where = f"{path}: " if path else ""
    try:
        return cls(**kwargs)
    except (LcwError, TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: {where}{exc}") from None


def _read(hint: Any, value: Any, ref: Any, source: str, path: str) -> Any:
    """The field value of TOML ``value`` for a field annotated ``hint`` whose default is ``ref``."""
    optional = _optional(hint)
    if value == "none" and optional:
        return None
    if isinstance(value, dict):
        return from_data(_table_class(hint, value, ref, source, path), value, source, path)
    if isinstance(value, list):
        item = _item_hint(hint)
        return tuple(_read(item, v, None, source, f"{path}[{k}]") for k, v in enumerate(value))
    if isinstance(ref, tuple) or _is_tuple(hint):
        raise ConfigError(f"{source}: {path}: an array is needed, got {value!r}")
    _check_scalar(hint, value, source, path)
    return value


SCALARS: dict[type, tuple[type, ...]] = {float: (float, int), int: (int,), bool: (bool,), str: (str,)}
"""The TOML value types a field of each scalar type takes."""


def _check_scalar(hint: Any, value: Any, source: str, path: str) -> None:
    """``value`` is of a scalar type ``hint`` allows (anything when ``hint`` names no scalar type)."""
    allowed = [t for t in (float, int, bool, str) if t in (hint, *typing.get_args(hint))]
    if not allowed:
        return
    ok = any(isinstance(value, SCALARS[t]) and (t is bool or not isinstance(value, bool)) for t in allowed)
    if not ok:
        names = " or ".join("a number" if t is float else t.__name__ for t in allowed)
        raise ConfigError(f"{source}: {path}: {names} is needed, got {value!r}")


def _table_class(hint: Any, value: dict[str, Any], ref: Any, source: str, path: str) -> type:
    if "type" in value:
        return object  # the table names its class
    if ref is not None and dataclasses.is_dataclass(ref):
        return type(ref)
    options = dataclasses_of(hint)
    if len(options) == 1:
        return options[0]
    names = ", ".join(c.__name__ for c in options) or "a settings class"
    raise ConfigError(f'{source}: {path}: name its class with type = "..." (one of {names})')


def _optional(hint: Any) -> bool:
    return type(None) in typing.get_args(hint) or hint is type(None)


def _is_tuple(hint: Any) -> bool:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return any(_is_tuple(a) for a in typing.get_args(hint))
    return origin is tuple or hint is tuple


def _item_hint(hint: Any) -> Any:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        for a in typing.get_args(hint):
            if _is_tuple(a):
                return _item_hint(a)
    args = typing.get_args(hint)
    return args[0] if args else Any


def _lookup(name: str, source: str, path: str) -> type:
    if ":" in name:
        module, _, qualname = name.partition(":")
        try:
            obj: Any = importlib.import_module(module)
            for part in qualname.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError):
            raise ConfigError(f"{source}: {_where(path, 'type')}: cannot import {name!r}") from None
        if not (isinstance(obj, type) and dataclasses.is_dataclass(obj)):
            raise ConfigError(f"{source}: {_where(path, 'type')}: {name!r} is not a settings class")
        return obj
    if name not in KNOWN:
        raise ConfigError(
            f"{source}: {_where(path, 'type')}: unknown settings class {name!r}; lcw's: "
            f"{', '.join(sorted(KNOWN))} (a class of one's own: 'module:Class')"
        )
    return KNOWN[name]


def _where(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


# ---------------------------------------------------------------------------------------- files
def write(obj: Any, path: str | Path, header: str = "") -> Path:
    """Write the settings object ``obj`` to the TOML file ``path`` (:func:`to_data`, :func:`dumps`)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(dumps(to_data(obj), header))
    return p


def read(cls: type, path: str | Path, extra: Iterable[str] = ()) -> tuple[Any, dict[str, Any]]:
    """The settings object of class ``cls`` in the TOML file ``path``, and the file's top-level keys named
    in ``extra`` (taken out before reading the settings). Raises :class:`lcw.errors.ConfigError` for a file
    that cannot be read or does not describe such settings."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read the settings file {p}: {exc.strerror or exc}") from None
    data = loads(text, p.name)
    kept = {k: data.pop(k) for k in list(extra) if k in data}
    return from_data(cls, data, p.name), kept
