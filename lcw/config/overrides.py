"""Changes of settings by dotted path, ``"disturbance.rate=inf"``: the scripts' options ``--set PATH=VALUE``
(a controller's settings: an RHC's :class:`lcw.rhc.RHCSettings`, the HZD's
:class:`lcw.baselines.hzd.HZDGains`) and ``--engine-set PATH=VALUE`` (the MuJoCo engine's
:class:`lcw.engines.MujocoSettings`), for any settings made of frozen dataclasses.

A field that holds a part of one of several kinds takes the kind's name, ``horizon=TwoStepHorizon``: the kinds
are the dataclasses of the field's annotation (``OneStepHorizon | TwoStepHorizon``) and those its metadata
names under :data:`KINDS` (``field(metadata={"kinds": {"hold": HeldTorques, "servo": TorsoServo}})``, by short
name and by class name), for a field annotated with a protocol. The part is then the kind's defaults."""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Iterable
from dataclasses import replace
from typing import Any

from lcw.config.codec import dataclasses_of
from lcw.errors import ControllerError, LcwError

KINDS = "kinds"
"""The key of a field's metadata that names the kinds of part it may hold (a mapping: name -> dataclass)."""


class _RefusedError(Exception):
    """An override that cannot be applied (raised as the caller's error kind by :func:`with_overrides`)."""


def with_overrides(settings: Any, overrides: Iterable[str], error: type[LcwError] = ControllerError) -> Any:
    """``settings`` with fields changed by ``"path=value"`` overrides, e.g. ``"disturbance.rate=inf"``,
    ``"torque_change.midstep_weight=1"``, ``"bumps.trust=0.1,0.3"``, ``"trigger=none"``: the path names
    fields of nested frozen dataclasses; the value is read by the type of the field (a number, an integer,
    true/false, a comma-separated tuple (nothing: the empty tuple, ``"extension.shorter="``), a word such
    as ``prediction.backend=pinocchio``, none, the kind of a part (module doc), ``impact_law=hold``). Every
    changed object is validated again (its own range checks). Raises ``error`` (default
    :class:`lcw.errors.ControllerError`) with the path on any problem."""
    for text in overrides:
        path, sep, value = text.partition("=")
        if not sep or not path.strip():
            raise error(f"override {text!r} is not PATH=VALUE (a dotted path to a field, =, its value)")
        try:
            settings = _set(settings, path.strip().split("."), value.strip(), path.strip())
        except _RefusedError as exc:
            raise error(str(exc)) from None
    return settings


def _set(obj: Any, names: list[str], value: str, path: str) -> Any:
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        raise _RefusedError(f"override {path!r}: {type(obj).__name__} has no fields to set")
    fields = {f.name: f for f in dataclasses.fields(obj)}
    name = names[0]
    if name not in fields:
        return _set_part(obj, fields, names, value, path)
    current = getattr(obj, name)
    if len(names) > 1:
        if current is None:
            raise _RefusedError(
                f"override {path!r}: {type(obj).__name__}.{name} is None here (this part is not in use); "
                "choose a profile that has it"
            )
        new = _set(current, names[1:], value, path)
    else:
        new = _parse(value, current, fields[name], type(obj), path)
    try:
        return replace(obj, **{name: new})
    except (LcwError, ValueError, TypeError) as exc:
        raise _RefusedError(f"override {path!r}: {exc}") from None


def _set_part(obj: Any, fields: dict[str, dataclasses.Field], names: list[str], value: str, path: str) -> Any:
    """The override of a part in one of ``obj``'s lists of parts, named by its ``name`` or class name:
    ``NAME=none`` removes it, ``NAME.FIELD=VALUE`` sets its field."""
    name = names[0]
    for list_name in fields:
        parts = getattr(obj, list_name)
        if not isinstance(parts, tuple):
            continue
        for k, part in enumerate(parts):
            if name not in (getattr(part, "name", None), type(part).__name__):
                continue
            new = list(parts)
            if len(names) > 1:
                new[k] = _set(part, names[1:], value, path)
            elif value.lower() == "none":
                del new[k]
            else:
                raise _RefusedError(
                    f"override {path!r}: the part {name} of {list_name} can be removed ({name}=none) or have "
                    f"its fields set ({name}.FIELD=VALUE)"
                )
            try:
                return replace(obj, **{list_name: tuple(new)})
            except (LcwError, ValueError, TypeError) as exc:
                raise _RefusedError(f"override {path!r}: {exc}") from None
    parts = [
        getattr(p, "name", type(p).__name__)
        for f in fields
        if isinstance(getattr(obj, f), tuple)
        for p in getattr(obj, f)
        if dataclasses.is_dataclass(p)
    ]
    listed = f"; its parts: {', '.join(parts)}" if parts else ""
    own = f"its fields: {', '.join(fields)}" if fields else "it has no fields"
    raise _RefusedError(
        f"override {path!r}: {type(obj).__name__} has no field or part {name!r}; {own}{listed}"
    )


def _parse(text: str, current: Any, field: dataclasses.Field, owner: type, path: str) -> Any:
    """The value of ``text`` for a field whose present value is ``current``."""
    lowered = text.lower()
    hints = typing.get_type_hints(owner)
    optional = "None" in str(hints.get(field.name, ""))
    if lowered == "none":
        if optional:
            return None
        raise _RefusedError(f"override {path!r}: this field cannot be none")
    if dataclasses.is_dataclass(current) or (
        current is None and optional and not _scalar_hint(hints[field.name])
    ):
        kinds = _kinds(field, hints[field.name])
        if text in kinds:
            try:
                return kinds[text]()
            except (LcwError, ValueError, TypeError) as exc:
                raise _RefusedError(f"override {path!r}: {text} has no defaults: {exc}") from None
        if kinds:
            raise _RefusedError(
                f"override {path!r}: {text!r} is no kind of this part; its kinds: {', '.join(kinds)} (or set "
                f"its fields, {path}.FIELD=VALUE)"
            )
        raise _RefusedError(
            f"override {path!r}: a part cannot be given as text; set its fields (e.g. {path}.FIELD=VALUE) or "
            "choose a profile that has it"
        )
    if isinstance(current, str):
        return text
    try:
        if isinstance(current, bool):
            if lowered in ("true", "1", "yes", "on"):
                return True
            if lowered in ("false", "0", "no", "off"):
                return False
            raise ValueError(text)
        if isinstance(current, tuple):
            return tuple(_number(x, current[0] if current else 0.0) for x in text.split(",")) if text else ()
        if isinstance(current, int):
            return int(text)
        return _number(text, 0.0)
    except ValueError:
        raise _RefusedError(
            f"override {path!r}: "
            f"{text!r} is not a valid {type(current).__name__ if current is not None else 'number'}"
        ) from None


def _kinds(field: dataclasses.Field, hint: Any) -> dict[str, type]:
    """The kinds of part a field may hold, by name (module doc)."""
    named = dict(field.metadata.get(KINDS, {}))
    classes = [*named.values(), *dataclasses_of(hint)]
    return {**named, **{c.__name__: c for c in classes}}


def _scalar_hint(hint: Any) -> bool:
    return any(t in str(hint) for t in ("float", "int", "bool"))


def _number(text: str, like: float) -> float:
    value = int(text) if isinstance(like, int) and not isinstance(like, bool) else float(text)
    if isinstance(value, float) and math.isnan(value):
        raise ValueError(text)
    return value
