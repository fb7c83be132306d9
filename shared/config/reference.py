"""The field reference of docs/CONFIG.md, written from the pydantic schemas themselves.

Every table row comes from a schema: the field's name, its type, its default, the range its
constraints allow, the unit its name ends in, its docstring (the meaning and the sign
convention) and where a value comes from. The last is the ``source`` of the field's
``json_schema_extra`` when it has one, or else the ``source`` its section declares in its
``model_config``. ``tankpilot docs config`` rewrites the part of docs/CONFIG.md between
:data:`BEGIN` and :data:`END`; ``tests/shared/config/test_reference.py`` fails when the file is
not what this module writes.
"""

from __future__ import annotations

import enum
import re
import types
import typing
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from shared.config.errors import format_number, numeric_bounds
from shared.config.model import ModelProfile
from shared.config.run import RunConfig
from shared.config.shore import ShoreConfig
from shared.config.tank import Tank

BEGIN = "<!-- BEGIN FIELD REFERENCE: written by `tankpilot docs config`, do not edit by hand -->"
END = "<!-- END FIELD REFERENCE -->"

#: The files the reference covers: (heading, the schema of the whole file, TOML file name).
FILES: tuple[tuple[str, type[BaseModel], str], ...] = (
    ("Model profile", ModelProfile, "<model>.toml"),
    ("Tank", Tank, "<tank>.toml"),
    ("Run", RunConfig, "<run>.toml"),
    ("Shore station", ShoreConfig, "shore.toml"),
)

#: Units read off the end of a field's name (the project names carry their unit, see
#: docs/ARCHITECTURE.md), longest suffix first.
UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("us_per_rps", "µs per rev/s"),
    ("us_per_deg", "µs/deg"),
    ("baud", "bit/s"),
    ("_rps_s2_per_m", "rev/s per m/s²"),
    ("_deg_per_m_s", "deg/(m·s)"),
    ("_rps_per_mps", "rev/s per m/s"),
    ("_rps_per_m", "rev/s per m"),
    ("_deg_per_m", "deg/m"),
    ("_rad_s2", "rad/s²"),
    ("_kg_m3", "kg/m³"),
    ("_deg_s", "deg/s"),
    ("_rad_s", "rad/s"),
    ("_per_s", "1/s"),
    ("_mps3", "m/s³"),
    ("_mps2", "m/s²"),
    ("_m_s", "m/s"),
    ("_mps", "m/s"),
    ("_deg", "deg"),
    ("_kg", "kg"),
    ("_m2", "m²"),
    ("_hz", "Hz"),
    ("_us", "µs"),
    ("_rps", "rev/s"),
    ("_mb", "MB"),
    ("_nd", "— (non-dimensional)"),
    ("_m", "m"),
    ("_s", "s"),
)


@dataclass(frozen=True)
class Row:
    """One field of one section, as the reference prints it."""

    key: str
    kind: str
    default: str
    allowed: str
    unit: str
    source: str
    meaning: str


@dataclass(frozen=True)
class Section:
    """One TOML table: ``[hull]``, ``[[rails]]``, or the file's top level (``path`` empty)."""

    path: str
    array: bool
    doc: str
    rows: tuple[Row, ...]


def _submodel(annotation: object) -> tuple[type[BaseModel], bool] | None:
    """The section class a field holds, and whether it is an array of them."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation, False
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        if len(inner) == 1:
            return _submodel(inner[0])
    if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        found = _submodel(args[0])
        if found is not None:
            return found[0], True
    return None


def _type_name(annotation: object) -> str:
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        text = " or ".join(_type_name(a) for a in inner)
        return f"{text} (optional)" if len(inner) < len(args) else text
    if origin is typing.Literal:
        return "one of " + ", ".join(f"`{a}`" for a in args)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"list of {_type_name(args[0])}"
        return f"{len(args)} × {_type_name(args[0])}" if len(set(args)) == 1 else "tuple"
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        return "one of " + ", ".join(f"`{m.value}`" for m in annotation)
    names = {float: "number", int: "integer", str: "text", bool: "true/false"}
    if isinstance(annotation, type) and annotation in names:
        return names[annotation]
    return str(annotation)


def _allowed(info: FieldInfo) -> str:
    low, high = numeric_bounds(info.metadata)
    parts: list[str] = []
    for m in info.metadata:
        if isinstance(m, annotated_types.MinLen):
            parts.append(f"≥ {m.min_length} characters")
        elif isinstance(m, annotated_types.MaxLen):
            parts.append(f"≤ {m.max_length} characters")
        elif getattr(m, "pattern", None):
            parts.append(f"matches `{m.pattern}`")
    if low or high:
        parts.insert(0, " ".join(p for p in (low, "value", high) if p))
    return "; ".join(parts) if parts else "—"


def _default(info: FieldInfo) -> str:
    if info.is_required():
        return "**required**"
    value = info.get_default(call_default_factory=True)
    if value is None:
        return "absent"
    if isinstance(value, enum.Enum):
        return f"`{value.value}`"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, str):
        return f'`"{value}"`' if value else '`""`'
    if isinstance(value, tuple):
        return "`[" + ", ".join(format_number(v) for v in value) + "]`"
    return f"`{format_number(value)}`"


def _unit(name: str, info: FieldInfo) -> str:
    extra = info.json_schema_extra
    if isinstance(extra, dict) and isinstance(extra.get("unit"), str):
        return str(extra["unit"])
    annotation = info.annotation
    inner = [a for a in (annotation, *typing.get_args(annotation)) if a in (float, int)]
    if not inner and typing.get_origin(annotation) is not tuple:
        return "—"
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return "—"


def _source(info: FieldInfo, cls: type[BaseModel]) -> str:
    extra = info.json_schema_extra
    if isinstance(extra, dict) and isinstance(extra.get("source"), str):
        return str(extra["source"])
    section = cls.model_config.get("json_schema_extra")
    if isinstance(section, dict) and isinstance(section.get("source"), str):
        return str(section["source"])
    return ""


def _meaning(name: str, info: FieldInfo, cls: type[BaseModel]) -> str:
    """The field's docstring, or that of the same field in the class it overrides (a
    subclass that only changes a default keeps its parent's meaning)."""
    if info.description:
        return info.description
    for base in cls.__mro__[1:]:
        fields = getattr(base, "model_fields", None)
        if isinstance(fields, dict) and name in fields and fields[name].description:
            return str(fields[name].description)
    return ""


def _cell(text: str) -> str:
    """One table cell: one line, Sphinx roles as plain code, pipes escaped."""
    text = re.sub(r":(?:mod|func|class|meth|data|attr):`~?([^`]+)`", r"`\1`", text)
    return " ".join(text.split()).replace("|", "\\|")


def sections(root: type[BaseModel], path: str = "", array: bool = False) -> Iterator[Section]:
    """The sections of ``root``, depth first: its own fields, then each sub-table."""
    rows: list[Row] = []
    subs: list[tuple[str, type[BaseModel], bool]] = []
    for name, info in root.model_fields.items():
        sub = _submodel(info.annotation)
        if sub is not None:
            subs.append((name, sub[0], sub[1]))
            continue
        rows.append(
            Row(
                key=name,
                kind=_type_name(info.annotation),
                default=_default(info),
                allowed=_allowed(info),
                unit=_unit(name, info),
                source=_source(info, root),
                meaning=_meaning(name, info, root),
            )
        )
    yield Section(path, array, (root.__doc__ or "").strip(), tuple(rows))
    for name, cls, is_array in subs:
        yield from sections(cls, f"{path}.{name}" if path else name, is_array)


def render() -> str:
    """The generated part of docs/CONFIG.md, markers included."""
    out = [BEGIN, "", "## Field reference", ""]
    out.append(
        "Written from the schemas by `tankpilot docs config`. Columns: the key; its type; its "
        "default (**required** when it has none; *absent* when leaving it out means the "
        "program works the value out, the meaning says how); the values allowed; the unit; "
        "where a value comes from; the meaning and sign. A unit of — is a pure number. "
        "Sources: *drawing* (the model's "
        "lines plan and general arrangement), *measured* (on the model: weighing, an "
        "inclining or swing test, a bench calibration), *tank test* (captive or free-running "
        "tests of this hull), *estimate* (an empirical formula or a similar hull; the "
        "simulator says which values it estimated), *datasheet* (the device's manual), "
        "*tune* (`tankpilot tune` recommends it), *choice* (the operator's or the lab's "
        "setting), *rig* (how the lab wired and named its hardware)."
    )
    for heading, root, filename in FILES:
        out += ["", f"### {heading} (`{filename}`)", ""]
        for section in sections(root):
            if section.path:
                table = f"[[{section.path}]]" if section.array else f"[{section.path}]"
                out += [f"#### `{table}`", ""]
            if section.doc:
                out += [_cell(section.doc), ""]
            if not section.rows:
                continue
            out.append("| key | type | default | allowed | unit | source | meaning |")
            out.append("|---|---|---|---|---|---|---|")
            for r in section.rows:
                cells = (f"`{r.key}`", r.kind, r.default, r.allowed, r.unit, r.source, r.meaning)
                out.append("| " + " | ".join(_cell(c) for c in cells) + " |")
            out.append("")
    if out[-1] == "":
        out.pop()
    out += ["", END]
    return "\n".join(out)


def splice(document: str, reference: str) -> str:
    """``document`` with the text between the markers replaced by ``reference``; the
    reference appended when the markers are not there yet."""
    start = document.find(BEGIN)
    stop = document.find(END)
    if start < 0 or stop < start:
        return document.rstrip("\n") + "\n\n" + reference + "\n"
    return document[:start] + reference + document[stop + len(END) :]


def config_doc_path() -> Path:
    """docs/CONFIG.md of this checkout."""
    return Path(__file__).resolve().parents[2] / "docs" / "CONFIG.md"
