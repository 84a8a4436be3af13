"""Configuration as data: validated dataclasses with units in the names and bounds in the types.

Every configuration that a file can set (a navigator's ``params``, a follower's) is a
:func:`config_dataclass`: a frozen pydantic dataclass with ``extra="forbid"``, whose fields carry
their constraints in their types (:data:`PosFloat`, :data:`NonNegFloat`, ``Literal[...]``, ...).
Building one from a mapping with :func:`build_config` (what ``load_scenario`` does) or calling the
class directly validates it; a bad value raises the one error type :class:`ConfigError`
(``Class: field: reason``), which :func:`build_config` turns into a
:class:`~ftnav.errors.ScenarioError` ``FILE: navigator.params.FIELD: REASON``.

>>> from typing import Literal
>>> @config_dataclass
... class Demo:
...     speed_mps: PosFloat = 0.5
...     mode: Literal["fast", "slow"] = "fast"
>>> Demo(speed_mps=1).speed_mps
1.0
>>> build_config(Demo, {"speed_mps": -1}, "f.yaml", "navigator.params")
Traceback (most recent call last):
...
ftnav.errors.ScenarioError: f.yaml: navigator.params.speed_mps: must be > 0, got -1
>>> build_config(Demo, {"sped_mps": 1}, "f.yaml", "navigator.params")
Traceback (most recent call last):
...
ftnav.errors.ScenarioError: f.yaml: navigator.params.sped_mps: unknown key; did you mean 'speed_mps'?
"""

from __future__ import annotations

import dataclasses
import difflib
import re
import sys
import types
import typing
from collections.abc import Callable, Iterable
from typing import Annotated, Any, TypeVar

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, TypeAdapter, ValidationError
from pydantic.dataclasses import dataclass as _pydantic_dataclass
from pydantic.dataclasses import rebuild_dataclass

from ftnav.errors import InputError, ScenarioError

__all__ = [
    "ConfigError",
    "config_dataclass",
    "build_config",
    "did_you_mean",
    "validation_reason",
    "format_location",
    "PosFloat",
    "NonNegFloat",
    "FiniteFloat",
    "PosInt",
    "NonNegInt",
    "Fraction",
    "UnitFloat",
]

T = TypeVar("T")

PosFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
"""A finite number > 0."""
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
"""A finite number >= 0."""
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
"""Any finite number."""


def _not_bool(v: Any) -> Any:
    # pydantic's lax int takes True as 1; a count or an index given as true/false is a mistake
    if isinstance(v, bool):
        raise ValueError(f"must be an integer, got {v!r}")
    return v


PosInt = Annotated[int, BeforeValidator(_not_bool), Field(ge=1)]
"""An integer >= 1 (not a bool)."""
NonNegInt = Annotated[int, BeforeValidator(_not_bool), Field(ge=0)]
"""An integer >= 0 (not a bool)."""
Fraction = Annotated[float, Field(gt=0, le=1)]
"""A number in ``(0, 1]``."""
UnitFloat = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]
"""A number in ``[0, 1]``."""

_CONFIG = ConfigDict(extra="forbid", arbitrary_types_allowed=True)


class ConfigError(InputError, ValueError):
    """A configuration value is invalid: ``Class: field: reason``.

    The one error type of every :func:`config_dataclass` (also a ``ValueError``, as a bad
    argument is in Python).

    >>> str(ConfigError("GapConfig", "r_safe_m", "must be > 0, got -1"))
    'GapConfig: r_safe_m: must be > 0, got -1'
    """


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """``"; did you mean 'X'?"`` for the closest of ``choices``, or the list of choices.

    >>> did_you_mean("gpa", ["goto", "gap", "dwa"])
    "; did you mean 'gap'?"
    >>> did_you_mean("zzz", ["goto", "gap"])
    '; choose one of: gap, goto'
    """
    opts = sorted(str(c) for c in choices)
    close = difflib.get_close_matches(str(word), opts, n=1, cutoff=0.6)
    if close:
        return f"; did you mean {close[0]!r}?"
    return f"; choose one of: {', '.join(opts)}" if opts else ""


def format_location(loc: Iterable[Any]) -> str:
    """A pydantic error location as a field path: ``("obstacles", 0, "radius") -> "obstacles[0].radius"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif isinstance(part, str) and (part.startswith("function-") or part in _UNION_TAGS):
            continue
        else:
            out += ("." if out else "") + str(part)
    return out


_UNION_TAGS = ("circle", "rect", "polygon", "wall", "tuple[float, float]", "float", "int", "str", "none")


def _show(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def validation_reason(err: dict[str, Any], allowed: Iterable[str] | None = None) -> tuple[str, str]:
    """``(field_suffix, reason)`` for one pydantic error, in ftnav's words (no "Value error, ...").

    ``field_suffix`` is a further field path the error itself names (a :class:`ConfigError`
    raised inside a validator), else "". ``allowed`` are the valid keys at the error's location
    (for the "did you mean" of an unknown key).
    """
    kind = err.get("type", "")
    ctx = err.get("ctx") or {}
    given = err.get("input")
    if kind in ("extra_forbidden", "unexpected_keyword_argument"):
        key = err["loc"][-1] if err.get("loc") else given
        return "", "unknown key" + (did_you_mean(str(key), allowed) if allowed is not None else "")
    if kind == "missing" or kind == "missing_argument":
        return "", "is required"
    if kind in ("value_error", "assertion_error"):
        e = ctx.get("error")
        if isinstance(e, InputError):
            return e.field, e.reason
        msg = str(e) if e is not None else str(err.get("msg", ""))
        for prefix in ("Value error, ", "Assertion failed, "):
            msg = msg.removeprefix(prefix)
        return "", msg
    bounds = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}
    if kind in bounds:
        limit = next(iter(ctx.values()))
        return "", f"must be {bounds[kind]} {limit:g}, got {_show(given)}" if isinstance(limit, float) else \
            f"must be {bounds[kind]} {limit}, got {_show(given)}"
    if kind == "finite_number":
        return "", f"must be a finite number, got {_show(given)}"
    if kind in ("float_parsing", "float_type"):
        return "", f"must be a number, got {_show(given)}"
    if kind in ("int_parsing", "int_type", "int_from_float"):
        return "", f"must be an integer, got {_show(given)}"
    if kind in ("bool_parsing", "bool_type"):
        return "", f"must be true or false, got {_show(given)}"
    if kind in ("string_type",):
        return "", f"must be a string, got {_show(given)}"
    if kind == "literal_error":
        return "", f"must be one of {ctx.get('expected', '')}, got {_show(given)}"
    if kind in ("tuple_type", "list_type"):
        return "", f"must be a list, got {_show(given)}"
    if kind in ("too_short", "too_long"):
        return "", f"must have {'at least' if kind == 'too_short' else 'at most'} " \
                   f"{ctx.get('min_length', ctx.get('max_length'))} items, got {ctx.get('actual_length')}"
    if kind in ("dataclass_type", "dataclass_args_type", "model_type", "dict_type", "model_attributes_type"):
        return "", f"must be a mapping, got {_show(given)}"
    msg = str(err.get("msg", kind))
    return "", msg[:1].lower() + msg[1:] + (f", got {_show(given)}" if "input" in err else "")


def _unwrap(tp: Any) -> list[Any]:
    """The classes a field annotation may hold (through Optional, unions, lists, Annotated)."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        return _unwrap(typing.get_args(tp)[0])
    if origin in (typing.Union, types.UnionType, list, tuple, dict):
        return [c for a in typing.get_args(tp) for c in _unwrap(a)]
    return [tp] if isinstance(tp, type) else []


def _fields_of(cls: Any) -> dict[str, Any] | None:
    if isinstance(cls, type) and issubclass(cls, BaseModel):
        return {n: f.annotation for n, f in cls.model_fields.items()}
    pyd = getattr(cls, "__pydantic_fields__", None)
    if pyd is not None:
        return {n: f.annotation for n, f in pyd.items()}
    if dataclasses.is_dataclass(cls):
        hints = typing.get_type_hints(cls, include_extras=True)
        return {f.name: hints.get(f.name, Any) for f in dataclasses.fields(cls)}
    return None


def allowed_keys(root: Any, loc: tuple[Any, ...]) -> list[str] | None:
    """The keys of the model or dataclass that holds ``loc[-1]`` under ``root``, or None."""
    current = [root]
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        nxt = []
        for c in current:
            f = _fields_of(c)
            if f is not None and part in f:
                nxt += _unwrap(f[part])
        if not nxt:  # a discriminated union's tag: keep the variants it names
            nxt = [c for c in current if part in typing.get_args((_fields_of(c) or {}).get("type"))]
        if not nxt:
            return None
        current = nxt
    for c in current:
        f = _fields_of(c)
        if f is not None:
            return sorted(f)
    return None


def _first_error(e: ValidationError, root: Any) -> tuple[str, str]:
    errs = e.errors()
    # a misspelled key also makes the key it meant "missing": name the misspelling (with its
    # suggestion) first
    extra = [x for x in errs if x.get("type") in ("extra_forbidden", "unexpected_keyword_argument")]
    err = extra[0] if extra else errs[0]
    loc = tuple(err.get("loc", ()))
    allowed = allowed_keys(root, loc) if err.get("type") in ("extra_forbidden", "unexpected_keyword_argument") else None
    suffix, reason = validation_reason(err, allowed)
    field = format_location(loc)
    if not suffix:  # "Prefix: name reason" from a validator that names a field in its message
        m = re.match(r"^(?:[^:]+: )?([A-Za-z_]\w*) (.+)$", reason)
        names = _fields_of(root) if not field else None
        if m and names and m.group(1) in names:
            suffix, reason = m.group(1), m.group(2)
    if suffix:
        field = f"{field}.{suffix}" if field else suffix
    if len(errs) > 1:
        reason += f" (+{len(errs) - 1} more)"
    return field, reason


def config_dataclass(cls: type[T] | None = None, /) -> Any:
    """Decorator: a frozen, slotted pydantic dataclass with ``extra="forbid"`` whose
    construction errors are :class:`ConfigError` (``Class: field: reason``)."""

    caller = sys._getframe(1)
    namespace = {**caller.f_globals, **caller.f_locals}  # names a class defined in a function uses

    def wrap(c: type[T]) -> type[T]:
        pc = _pydantic_dataclass(c, frozen=True, slots=True, config=_CONFIG)  # type: ignore[call-overload]
        if not getattr(pc, "__pydantic_complete__", True):
            rebuild_dataclass(pc, _types_namespace=namespace)
        init = pc.__init__

        def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
            try:
                init(self, *args, **kwargs)
            except ValidationError as e:
                field, reason = _first_error(e, pc)
                raise ConfigError(pc.__name__, field, reason) from None

        __init__.__doc__ = init.__doc__
        __init__.__signature__ = getattr(init, "__signature__", None)  # type: ignore[attr-defined]
        pc.__init__ = __init__
        return pc  # type: ignore[no-any-return]

    return wrap if cls is None else wrap(cls)


def build_config(cls: Callable[..., T] | type[T], params: Any, source: str, where: str) -> T:
    """Validate ``params`` (a mapping, or an instance of ``cls``) into a ``cls``; a bad value
    raises :class:`~ftnav.errors.ScenarioError` ``source: where.field: reason``."""
    if isinstance(cls, type) and isinstance(params, cls):
        return params
    if params is None:
        params = {}
    if not isinstance(params, dict):
        raise ScenarioError(source, where, f"must be a mapping, got {_show(params)}")
    if dataclasses.is_dataclass(cls) and not hasattr(cls, "__pydantic_config__"):
        # a plain dataclass: pydantic would ignore unknown keys, a misspelling must not pass
        names = [f.name for f in dataclasses.fields(cls) if f.init]
        bad = sorted(set(params) - set(names))
        if bad:
            raise ScenarioError(source, _join(where, str(bad[0])), "unknown key" + did_you_mean(bad[0], names))
    try:
        return TypeAdapter(cls).validate_python(params)  # type: ignore[no-any-return]
    except ValidationError as e:
        field, reason = _first_error(e, cls)
        raise ScenarioError(source, _join(where, field), reason) from None
    except InputError as e:  # raised outside pydantic's wrapping (e.g. a nested constructor)
        raise ScenarioError(source, _join(where, e.field), e.reason) from None


def _join(where: str, field: str) -> str:
    return f"{where}.{field}" if where and field else (where or field)
