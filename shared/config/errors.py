"""Configuration errors that name the file, the field, the value and what is allowed.

A malformed or out-of-range configuration stops a program at start with one clear
message, never a traceback and never a silently clamped value. :class:`ConfigError` carries
one or more :class:`ConfigProblem` and formats them, one per line::

    kvlcc2.toml: hull.beam_m = -1.27: must be > 0 (allowed: 0 < value ≤ 100)
"""

from __future__ import annotations

import math
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any

import annotated_types
from pydantic import BaseModel, ValidationError


@dataclass(frozen=True, slots=True)
class ConfigProblem:
    """One thing wrong with a configuration.

    Attributes:
        field: dotted path of the field (``hull.beam_m``), ``""`` for the whole file.
        value: the offending value as written (``None`` when missing).
        message: what is wrong, in words.
        allowed: what would be accepted (a range, a set of choices), ``""`` if not known.
    """

    field: str
    value: Any
    message: str
    allowed: str = ""

    def render(self) -> str:
        if not self.field:
            text = self.message
        else:
            head = self.field if self.value is None else f"{self.field} = {self.value!r}"
            text = f"{head}: {self.message}"
        if self.allowed:
            text += f" (allowed: {self.allowed})"
        return text


class ConfigError(ValueError):
    """A configuration that cannot be used. ``str()`` is the message to show the user."""

    def __init__(self, source: str, problems: Sequence[ConfigProblem]) -> None:
        self.source = source
        self.problems = tuple(problems)
        super().__init__(self._render())

    def _render(self) -> str:
        if len(self.problems) == 1:
            return f"{self.source}: {self.problems[0].render()}"
        lines = [f"{self.source}: {len(self.problems)} problems"]
        lines += [f"  - {p.render()}" for p in self.problems]
        return "\n".join(lines)

    @classmethod
    def single(
        cls, source: str, field: str, value: Any, message: str, allowed: str = ""
    ) -> ConfigError:
        return cls(source, [ConfigProblem(field, value, message, allowed)])


def format_number(x: object) -> str:
    """A number as a person writes it: a whole float without its ``.0``."""
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return str(x)


def numeric_bounds(metadata: Sequence[Any]) -> tuple[str, str]:
    """A field's lower and upper bound from its constraints, as text around ``value``
    (``"0 <"``, ``"≤ 100"``); ``""`` for a side without one."""
    lower = upper = ""
    for m in metadata:
        if isinstance(m, annotated_types.Gt):
            lower = f"{format_number(m.gt)} <"
        elif isinstance(m, annotated_types.Ge):
            lower = f"{format_number(m.ge)} ≤"
        elif isinstance(m, annotated_types.Lt):
            upper = f"< {format_number(m.lt)}"
        elif isinstance(m, annotated_types.Le):
            upper = f"≤ {format_number(m.le)}"
    return lower, upper


def _describe_annotation(annotation: Any, metadata: Sequence[Any]) -> str:
    """Human description of what a field accepts, from its type and constraints."""
    low, high = numeric_bounds(metadata)
    lower = f"{low} " if low else ""
    upper = f" {high}" if high else ""
    for m in metadata:
        if isinstance(m, annotated_types.MaxLen):
            upper = f" (at most {m.max_length} characters)"
    if lower or upper:
        return f"{lower}value{upper}"
    inner = _unwrap_optional(annotation)
    if isinstance(inner, type) and issubclass(inner, Enum):
        return "one of " + ", ".join(repr(e.value) for e in inner)
    origin = typing.get_origin(inner)
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(inner))
    if inner is float:
        return "a finite number"
    if inner is int:
        return "a whole number"
    if inner is bool:
        return "true or false"
    if inner is str:
        return "a text string"
    return ""


def _unwrap_optional(annotation: Any) -> Any:
    args = typing.get_args(annotation)
    if args and type(None) in args:
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1:
            return rest[0]
    return annotation


def _submodel(annotation: Any) -> type[BaseModel] | None:
    inner = _unwrap_optional(annotation)
    if isinstance(inner, type) and issubclass(inner, BaseModel):
        return inner
    origin = typing.get_origin(inner)
    if origin in (dict, typing.Union):
        for a in typing.get_args(inner):
            sub = _submodel(a)
            if sub is not None:
                return sub
    if origin in (list, tuple):
        for a in typing.get_args(inner):
            sub = _submodel(a)
            if sub is not None:
                return sub
    return None


def allowed_for(model_cls: type[BaseModel], loc: Sequence[int | str]) -> str:
    """What the field at ``loc`` of ``model_cls`` accepts, described for a user."""
    cls: type[BaseModel] | None = model_cls
    for i, part in enumerate(loc):
        if cls is None:
            return ""
        if isinstance(part, int):
            continue
        field = cls.model_fields.get(part)
        if field is None:
            if i == len(loc) - 1:
                return "one of " + ", ".join(sorted(cls.model_fields))
            return ""
        if i == len(loc) - 1:
            return _describe_annotation(field.annotation, field.metadata)
        cls = _submodel(field.annotation)
    return ""


def _message(err: Any) -> str:
    kind = err.get("type", "")
    ctx = err.get("ctx") or {}
    if kind == "missing":
        return "is required but missing"
    if kind == "extra_forbidden":
        return "is not a known setting"
    if kind == "finite_number":
        return "must be a finite number (NaN and infinity are not allowed)"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        sym = {
            "greater_than": ">",
            "greater_than_equal": "≥",
            "less_than": "<",
            "less_than_equal": "≤",
        }
        key = {
            "greater_than": "gt",
            "greater_than_equal": "ge",
            "less_than": "lt",
            "less_than_equal": "le",
        }
        return f"must be {sym[kind]} {format_number(ctx.get(key[kind]))}"
    msg = str(err.get("msg", "is invalid"))
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    if msg.startswith("Assertion failed, "):
        msg = msg[len("Assertion failed, ") :]
    return msg[0].lower() + msg[1:] if msg else "is invalid"


def _clean_value(err: Any) -> Any:
    if err.get("type") == "missing":
        return None
    value = err.get("input")
    if isinstance(value, dict):
        return None  # a whole section: the message says what is wrong with it
    if isinstance(value, float) and math.isnan(value):
        return float("nan")
    return value


def from_validation_error(
    source: str, exc: ValidationError, model_cls: type[BaseModel], prefix: Sequence[str] = ()
) -> ConfigError:
    """Turn pydantic's error into a :class:`ConfigError` naming file, field, value, range."""
    problems = []
    for err in exc.errors():
        loc = tuple(err.get("loc", ()))
        # pydantic adds the tag of a union member to the location; drop non-field parts
        path = ".".join(str(p) for p in (*prefix, *loc))
        allowed = allowed_for(model_cls, loc) if loc else ""
        problems.append(problem_from_error(err, path, allowed))
    return ConfigError(source, problems)


def problem_from_error(err: Any, field: str, allowed: str = "") -> ConfigProblem:
    """One pydantic error (an item of ``ValidationError.errors()``, or of a web framework's
    request validation error) as a :class:`ConfigProblem` at ``field``, worded as every
    configuration error is."""
    return ConfigProblem(field, _clean_value(err), _message(err), allowed)
