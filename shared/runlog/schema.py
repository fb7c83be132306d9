"""Record schemas of a run log: record types, their fields, units, types and resolution.

Every run log carries the schemas it was written with in its header (docs/RUNLOG.md), so a
reader never needs the writer's code: a log written before a field was added simply has no
column for it. The onboard registry of record types is ``onboard/runlog/records.py``.

Field types (how a value is stored, :mod:`shared.runlog.columns`):

========  ==========================================================================
``int``   a whole number, |v| < 2⁶²; optional ``labels`` name its values (an enum)
``bool``  True / False
``fixed`` a real number at a declared resolution of 10^−``decimals``: stored as the integer
          k = round(v · 10^d) and read back as k / 10^d (correctly rounded), so a value
          that is already a decimal with ≤ d places (every sensor reading) comes back
          bit-identical; NaN, ±inf and |k| ≥ 2⁵² are stored verbatim as float64
``f32``   IEEE 754 binary32 (7 significant digits, any scale)
``f64``   IEEE 754 binary64 (exact)
``str``   UTF-8 text
``map``   named reals (a diagnostics dict): str → ``value_type`` (``f32`` or ``f64``)
========  ==========================================================================

Every record type's first field is ``t_s``, ``fixed`` with 6 decimals (1 µs): the onboard
clock time the record refers to.
"""

from __future__ import annotations

import numbers
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum, StrEnum
from typing import Any

import numpy as np

from shared.sonar_geometry import Side


def enum_labels(enum_cls: type[IntEnum]) -> dict[int, str]:
    """The ``labels`` of an ``int`` field that stores ``enum_cls``: each value's name, lower
    case (``RunState.RUNNING`` → ``"running"``)."""
    return {int(e): e.name.lower() for e in enum_cls}


#: How a sonar side is stored in an ``int`` field (the run log's records, the shore's
#: archive columns): port 0, starboard 1; :data:`SIDE_LABELS` names each code.
SIDE_CODE = {Side.PORT: 0, Side.STARBOARD: 1}
SIDE_LABELS = {code: side.value for side, code in SIDE_CODE.items()}


class FieldType(StrEnum):
    """How a field's values are stored (see the module docstring)."""

    INT = "int"
    BOOL = "bool"
    FIXED = "fixed"
    F32 = "f32"
    F64 = "f64"
    STR = "str"
    MAP = "map"


#: Largest magnitude of an ``int`` field: deltas of two such values fit in an int64.
INT_LIMIT = 1 << 62
#: Decimals a ``fixed`` field may declare (10^d must be exact in binary64: d ≤ 22; 12 is
#: already 1 ps on a time axis).
MAX_DECIMALS = 12
#: Longest text of a ``str`` value and of a ``map`` key, in UTF-8 bytes.
MAX_STR_BYTES = 65_535
MAX_KEY_BYTES = 255

NAME_PATTERN = re.compile(r"^[a-z][a-z0-9_]{0,47}$")


class SchemaError(ValueError):
    """A record schema that cannot be used (names the record type and field)."""


@dataclass(frozen=True, slots=True)
class FieldSpec:
    """One field of a record type.

    Attributes:
        name: lower-case identifier, unique in its record type.
        type: how values are stored.
        unit: the unit of the value (``"s"``, ``"rad"``, ``"mm"``, ``""`` for none).
        doc: one line saying what the value is, with its frame and sign convention.
        decimals: for ``fixed``, the resolution 10^−decimals in ``unit``.
        labels: for ``int``, names of its values (``{0: "port", 1: "starboard"}``).
        value_type: for ``map``, how the values are stored (``f32`` or ``f64``).
    """

    name: str
    type: FieldType
    unit: str = ""
    doc: str = ""
    decimals: int = 0
    labels: Mapping[int, str] = field(default_factory=dict)
    value_type: FieldType = FieldType.F32

    def __post_init__(self) -> None:
        where = f"field {self.name!r}"
        if not NAME_PATTERN.match(self.name):
            raise SchemaError(f"{where}: a name is lower-case letters, digits and _ (≤ 48)")
        if not isinstance(self.type, FieldType):
            raise SchemaError(f"{where}: type must be one of {', '.join(FieldType)}")
        if self.type is FieldType.FIXED and not 0 <= self.decimals <= MAX_DECIMALS:
            raise SchemaError(f"{where}: decimals must be 0..{MAX_DECIMALS}, got {self.decimals}")
        if self.type is not FieldType.FIXED and self.decimals != 0:
            raise SchemaError(f"{where}: decimals only apply to fixed fields")
        if self.labels and self.type is not FieldType.INT:
            raise SchemaError(f"{where}: labels only apply to int fields")
        if self.type is FieldType.MAP and self.value_type not in (FieldType.F32, FieldType.F64):
            raise SchemaError(f"{where}: a map's value_type must be f32 or f64")

    def to_json(self) -> dict[str, Any]:
        """The field as it appears in a log header."""
        out: dict[str, Any] = {"name": self.name, "type": self.type.value, "unit": self.unit}
        if self.doc:
            out["doc"] = self.doc
        if self.type is FieldType.FIXED:
            out["decimals"] = self.decimals
        if self.labels:
            out["labels"] = {str(k): v for k, v in sorted(self.labels.items())}
        if self.type is FieldType.MAP:
            out["value_type"] = self.value_type.value
        return out

    @staticmethod
    def from_json(obj: Mapping[str, Any]) -> FieldSpec:
        """Read a field from a log header (unknown keys are ignored: later versions may add
        some)."""
        try:
            kind = FieldType(obj["type"])
        except ValueError:
            raise SchemaError(f"field {obj.get('name')!r}: unknown type {obj['type']!r}") from None
        labels = {int(k): str(v) for k, v in dict(obj.get("labels", {})).items()}
        return FieldSpec(
            name=str(obj["name"]),
            type=kind,
            unit=str(obj.get("unit", "")),
            doc=str(obj.get("doc", "")),
            decimals=int(obj.get("decimals", 0)),
            labels=labels,
            value_type=FieldType(obj.get("value_type", "f32")),
        )

    def check(self, value: object) -> str | None:
        """Why ``value`` cannot be stored in this field, or ``None`` if it can."""
        t = self.type
        if t is FieldType.FIXED or t is FieldType.F32 or t is FieldType.F64:
            if type(value) is float:
                return None  # the common case, first
            return _number_problem(value)
        if t is FieldType.INT:
            return _int_problem(value)
        if t is FieldType.BOOL:
            return None if _is_bool(value) else "must be True or False"
        if t is FieldType.STR:
            if not isinstance(value, str):
                return "must be text"
            if len(value) * 4 > MAX_STR_BYTES and len(value.encode()) > MAX_STR_BYTES:
                return f"must be at most {MAX_STR_BYTES} bytes of UTF-8"
            return None
        return _map_problem(value)


def _is_bool(value: object) -> bool:
    return isinstance(value, (bool, np.bool_))


def _number_problem(value: object) -> str | None:
    if _is_bool(value) or not isinstance(value, numbers.Real):
        return "must be a number"
    if isinstance(value, numbers.Integral) and abs(int(value)) >= 2**53:
        return "an integer this large is not exact as a real number (allowed: |v| < 2^53)"
    return None


def _int_problem(value: object) -> str | None:
    if _is_bool(value) or not isinstance(value, numbers.Integral):
        return "must be a whole number"
    if not -INT_LIMIT < int(value) < INT_LIMIT:
        return "is too large (allowed: |v| < 2^62)"
    return None


def _map_problem(value: object) -> str | None:
    if not isinstance(value, Mapping):
        return "must be a dict of name → number"
    for k, v in value.items():
        if not isinstance(k, str) or not k or len(k.encode()) > MAX_KEY_BYTES:
            return f"key {k!r} must be non-empty text of at most {MAX_KEY_BYTES} bytes"
        if type(v) is float:
            continue
        problem = _number_problem(v)
        if problem is not None:
            return f"value of {k!r} {problem}"
    return None


@dataclass(frozen=True, slots=True)
class RecordSchema:
    """One record type: its numeric id in the file, its name and its fields.

    Attributes:
        id: 1..65535, unique in a log and never reused for another meaning.
        name: lower-case identifier (``imu_raw``, ``heading``...).
        fields: the fields in storage order; the first is always ``t_s``.
        doc: what one record of this type is.
    """

    id: int
    name: str
    fields: tuple[FieldSpec, ...]
    doc: str = ""

    def __post_init__(self) -> None:
        where = f"record type {self.name!r}"
        if not NAME_PATTERN.match(self.name):
            raise SchemaError(f"{where}: a name is lower-case letters, digits and _ (≤ 48)")
        if not 1 <= self.id <= 0xFFFF:
            raise SchemaError(f"{where}: id must be 1..65535, got {self.id}")
        if not self.fields:
            raise SchemaError(f"{where}: needs at least the field t_s")
        t = self.fields[0]
        if t.name != "t_s" or t.type is not FieldType.FIXED or t.decimals != 6:
            raise SchemaError(f"{where}: the first field must be t_s, fixed with 6 decimals")
        names = [f.name for f in self.fields]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise SchemaError(f"{where}: duplicate fields {', '.join(dupes)}")

    @property
    def field_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    def to_json(self) -> dict[str, Any]:
        """The record type as it appears in a log header."""
        out: dict[str, Any] = {"id": self.id, "name": self.name}
        if self.doc:
            out["doc"] = self.doc
        out["fields"] = [f.to_json() for f in self.fields]
        return out

    @staticmethod
    def from_json(obj: Mapping[str, Any]) -> RecordSchema:
        """Read a record type from a log header."""
        return RecordSchema(
            id=int(obj["id"]),
            name=str(obj["name"]),
            fields=tuple(FieldSpec.from_json(f) for f in obj["fields"]),
            doc=str(obj.get("doc", "")),
        )


def check_record(schema: RecordSchema, values: tuple[object, ...]) -> None:
    """Raise if ``values`` cannot be stored as one record of ``schema``.

    Raises:
        TypeError: wrong number of values, or a value of the wrong kind; the message names
            the record type, the field and the value.
    """
    if len(values) != len(schema.fields):
        raise TypeError(
            f"record {schema.name!r} takes {len(schema.fields)} values "
            f"({', '.join(schema.field_names)}), got {len(values)}"
        )
    for spec, v in zip(schema.fields, values, strict=True):
        problem = spec.check(v)
        if problem is not None:
            raise TypeError(f"record {schema.name!r} field {spec.name!r} = {v!r}: {problem}")
