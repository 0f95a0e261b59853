"""The scenario schema's machinery: typed sections as frozen dataclasses, one generic loader.

A section is a dataclass whose fields carry their YAML key's unit, meaning and
checks as field metadata (:func:`key`); :func:`load` walks a mapping against it
once, at load, converting each value by the field's annotation and raising
:class:`~.errors.ScenarioError` with the dotted key (``leader.gains.x.kp``,
``robots.initial_poses[1]``) at the first problem. After that every value is
typed: nothing downstream re-parses a raw mapping.

Why dataclasses and not pydantic v2: the sections are the very parameter
objects the maths takes (``TorqueGains``, ``QuadrotorParams`` ...), frozen and
dependency-free, so the core stays numpy/scipy only; and every error keeps the
dotted key and wording of the project's one-line messages without translating
pydantic's location tuples and texts (the bad-scenario tests pin both).

Annotations understood: ``float`` (finite, by :func:`validate.number`; metadata
``positive``, ``nonneg``, ``allow_inf``, ``lo``/``hi``), ``int`` (not bool;
``lo``/``hi``), ``bool``, ``str``, an :class:`enum.Enum` (by value), ``tuple[T, ...]``
and ``tuple[T, T, T]`` (fixed length), ``Optional[T]`` (None allowed), a nested
section (loaded on the parent's default as base), or anything with a ``parse``
callable in its metadata (``parse(value, key)``). A section may define
``_check(self, key)`` for rules across its fields (it runs once its fields are typed), and
a static ``_check_raw(cfg, key)`` for rules on which keys are given together (before).
Absent keys keep the section's defaults (or, for a nested section, the parent
default's values: ``leader.gains.x: {td: 1}`` keeps x's kp); a key without a
default is required unless the section is loaded on a base.
"""
from __future__ import annotations

import dataclasses
import enum
import typing
from dataclasses import MISSING, dataclass
from typing import Any, Callable, Iterator, Optional, TypeVar

from .errors import ScenarioError
from .validate import check_keys, number

T = TypeVar("T")


@dataclass(frozen=True)
class KeyInfo:
    """What a field's metadata says about its YAML key (unit, meaning, checks)."""

    unit: str = ""
    doc: str = ""
    positive: bool = False
    nonneg: bool = False
    allow_inf: bool = False
    lo: Optional[float] = None
    hi: Optional[float] = None
    hi_open: bool = False
    lo_open: bool = False
    message: str = ""                   # replaces the generic range message
    parse: Optional[Callable[[Any, str], Any]] = None
    length: Optional[int] = None        # fixed length of a tuple[T, ...]
    section: Optional[type] = None      # with ``parse``: the section it loads (for :func:`walk` and the docs)


def key(default: Any = MISSING, unit: str = "", doc: str = "", *, factory: Any = MISSING, **checks: Any) -> Any:
    """A dataclass field of a schema section: its default (none: required), unit, meaning and checks."""
    meta = {"schema": KeyInfo(unit=unit, doc=doc, **checks)}
    if factory is not MISSING:
        return dataclasses.field(default_factory=factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def info(f: dataclasses.Field) -> KeyInfo:
    return f.metadata.get("schema", KeyInfo())


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _optional(tp: Any) -> tuple[bool, Any]:
    if typing.get_origin(tp) is typing.Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return True, args[0]
    return False, tp


def _enum(value: Any, tp: type[enum.Enum], k: str) -> enum.Enum:
    choices = [m.value for m in tp]
    for m in tp:
        if value == m.value and type(value) is type(m.value):
            return m
    shown = " or ".join(repr(c) for c in choices) if len(choices) == 2 else "one of " + ", ".join(map(str, choices))
    raise ScenarioError(k, f"must be {shown}, got {value!r}")


def _range(x: float, meta: KeyInfo, k: str, what: str) -> None:
    lo_bad = meta.lo is not None and (x <= meta.lo if meta.lo_open else x < meta.lo)
    hi_bad = meta.hi is not None and (x >= meta.hi if meta.hi_open else x > meta.hi)
    if lo_bad or hi_bad:
        if meta.message:
            raise ScenarioError(k, f"{meta.message}, got {x!r}")
        if meta.lo is not None and meta.hi is not None:
            raise ScenarioError(k, f"must be {what} from {meta.lo:g} to {meta.hi:g}, got {x!r}")
        bound = f"> {meta.lo:g}" if meta.lo_open else f">= {meta.lo:g}" if meta.lo is not None else (
            f"< {meta.hi:g}" if meta.hi_open else f"<= {meta.hi:g}")
        raise ScenarioError(k, f"must be {what} {bound}, got {x!r}")


def _tuple(value: Any, args: tuple, meta: KeyInfo, k: str, base: Any) -> tuple:
    if len(args) == 2 and args[1] is Ellipsis:
        item_tp, n = args[0], meta.length
    else:
        item_tp, n = None, len(args)
    if not isinstance(value, (list, tuple)):
        what = meta.message or ("expected a list of numbers" if float in (item_tp, *args) else "expected a list")
        raise ScenarioError(k, f"{what}, got {value!r}")
    if n is not None and len(value) != n:
        raise ScenarioError(k, f"expected {n} values, got {len(value)}")
    item_meta = dataclasses.replace(meta, length=None)
    return tuple(convert(v, item_tp if item_tp is not None else args[i], item_meta, f"{k}[{i}]", None)
                 for i, v in enumerate(value))


def _bool(value: Any, meta: KeyInfo, k: str) -> bool:
    if not isinstance(value, bool):
        raise ScenarioError(k, f"must be true or false, got {value!r}")
    return value


def _int(value: Any, meta: KeyInfo, k: str) -> int:
    what = meta.message or "must be an integer" + _int_range(meta)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(k, f"{what}, got {value!r}")
    _range(value, dataclasses.replace(meta, message=what), k, "an integer")
    return value


def _float(value: Any, meta: KeyInfo, k: str) -> float:
    x = number(value, k, positive=meta.positive, nonneg=meta.nonneg, allow_inf=meta.allow_inf)
    _range(x, meta, k, "a number")
    return x


def _str(value: Any, meta: KeyInfo, k: str) -> str:
    if not isinstance(value, str):
        raise ScenarioError(k, f"expected a string, got {value!r}")
    return value


_SCALARS: dict[type, Callable[[Any, KeyInfo, str], Any]] = {bool: _bool, int: _int, float: _float, str: _str}


def convert(value: Any, tp: Any, meta: KeyInfo, k: str, base: Any = None) -> Any:
    """``value`` of key ``k`` as the annotation ``tp`` says (module doc); ScenarioError naming ``k``.

    ``base``: for a nested section, the instance whose values its absent keys keep.
    """
    if meta.parse is not None:
        return meta.parse(value, k)
    opt, tp = _optional(tp)
    if value is None and opt:
        return None
    if dataclasses.is_dataclass(tp):
        return load(tp, value, k, base=base)
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return _enum(value, tp, k)
    if tp in _SCALARS:
        return _SCALARS[tp](value, meta, k)
    if typing.get_origin(tp) is tuple:
        return _tuple(value, typing.get_args(tp), meta, k, base)
    raise TypeError(f"schema: no converter for {tp!r} ({k})")


def _int_range(meta: KeyInfo) -> str:
    if meta.lo is not None and meta.hi is not None:
        return f" from {meta.lo:g} to {meta.hi:g}"
    if meta.lo is not None:
        return f" >= {meta.lo:g}"
    return ""


def fields_of(cls: type) -> list[dataclasses.Field]:
    """The YAML keys of section ``cls``: its init fields (``init=False`` ones are derived)."""
    return [f for f in dataclasses.fields(cls) if f.init]


def required(f: dataclasses.Field) -> bool:
    return f.default is MISSING and f.default_factory is MISSING  # type: ignore[misc]


def load(cls: type[T], cfg: Any, k: str, base: Optional[T] = None) -> T:
    """Section ``cls`` from the mapping ``cfg`` at dotted key ``k`` (None: every default).

    ``base``: the instance whose values the absent keys keep (default: ``cls()``'s defaults).
    Unknown and missing keys, and each value, raise ScenarioError naming its dotted key.
    """
    fs = fields_of(cls)
    if base is None and not any(required(f) for f in fs):
        base = cls()
    needed = [] if base is not None else [f.name for f in fs if required(f)]
    # an absent (None) section is its defaults; one with required keys, or the file itself, must be a mapping
    cfg = check_keys(cfg, k, [f.name for f in fs], needed, none_ok=bool(k) and not needed)
    pre = getattr(cls, "_check_raw", None)
    if pre is not None:
        pre(cfg, k)
    hints = _hints(cls)
    values: dict[str, Any] = {}
    for f in fs:
        if f.name not in cfg:
            continue
        sub = f"{k}.{f.name}" if k else f.name
        inner = getattr(base, f.name) if base is not None else default_of(f)
        inner = None if inner is MISSING else inner
        values[f.name] = convert(cfg[f.name], hints[f.name], info(f), sub, inner)
    obj = dataclasses.replace(base, **values) if base is not None else cls(**values)
    check = getattr(obj, "_check", None)
    if check is not None:
        check(k)
    return obj


def walk(cls: type, prefix: str = "") -> Iterator[tuple[str, dataclasses.Field, Any]]:
    """(dotted key, field, annotation) of every key of section ``cls`` and of its nested sections."""
    hints = _hints(cls)
    for f in fields_of(cls):
        k = f"{prefix}.{f.name}" if prefix else f.name
        yield k, f, hints[f.name]
        _, tp = _optional(hints[f.name])
        sub = info(f).section if info(f).parse is not None else tp
        if dataclasses.is_dataclass(sub):
            yield from walk(sub, k)


def default_of(f: dataclasses.Field) -> Any:
    """A field's default value (MISSING when required)."""
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:  # type: ignore[misc]
        return f.default_factory()  # type: ignore[misc]
    return MISSING


__all__ = ["KeyInfo", "key", "info", "load", "convert", "walk", "fields_of", "required", "default_of"]
