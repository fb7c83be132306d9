"""Fuzz of the configuration files (shared/config): any text is a valid configuration or a
ConfigError, never another exception; a shipped file with one value replaced by anything a
TOML file can hold is accepted or refused with the replaced field named. Seeded
(tests/conftest.py's hypothesis profile)."""

from __future__ import annotations

import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from shared.config import ConfigError, ModelProfile, RunConfig, Tank, loads_config
from shared.config.builtin import resolve_model_path, resolve_tank_path

MODEL = resolve_model_path("trawler").read_text(encoding="utf-8")
TANK = resolve_tank_path("etsin-upm").read_text(encoding="utf-8")
#: ``key = value`` lines whose value is a number, and the [section] each is in.
NUMBER_LINE = re.compile(r"^(?P<key>[a-z_0-9]+)\s*=\s*(?P<value>[-+0-9.eE_]+)\s*(?:#.*)?$")


def _numeric_lines(text: str) -> list[tuple[int, str, str]]:
    """(line index, dotted field path, key) of every numeric ``key = value`` line."""
    out, section = [], ""
    for i, line in enumerate(text.splitlines()):
        if m := re.match(r"^\[(?P<s>[a-z_.0-9]+)\]", line):
            section = m.group("s")
        elif m := NUMBER_LINE.match(line.strip()):
            key = m.group("key")
            out.append((i, f"{section}.{key}" if section else key, key))
    return out


MODEL_LINES = _numeric_lines(MODEL)
TANK_LINES = _numeric_lines(TANK)


#: Anything a TOML value can be: numbers of every size and kind, strings, booleans, arrays,
#: inline tables.
def _toml_float(x: float) -> str:
    if x != x:
        return "nan"
    if x in (float("inf"), float("-inf")):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def _toml_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


printable = st.characters(exclude_categories=("Cc", "Cs"))
toml_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(_toml_float),
    st.integers(-(2**63), 2**63 - 1).map(str),
    st.text(printable, max_size=20).map(_toml_string),
    st.booleans().map(lambda b: "true" if b else "false"),
    st.lists(st.integers(-5, 5), max_size=3).map(lambda xs: "[" + ", ".join(map(str, xs)) + "]"),
    st.just("{ a = 1 }"),
)


@given(st.text(max_size=300))
@pytest.mark.parametrize("schema", [ModelProfile, Tank, RunConfig])
def test_any_text_is_a_configuration_or_a_config_error(
    schema: type[ModelProfile] | type[Tank] | type[RunConfig], text: str
) -> None:
    try:
        loads_config(text, schema, source="fuzz.toml")
    except ConfigError as exc:
        assert str(exc).startswith("fuzz.toml: ")


def _replaced(text: str, index: int, value: str) -> str:
    lines = text.splitlines()
    key = lines[index].split("=", 1)[0]
    lines[index] = f"{key}= {value}"
    return "\n".join(lines) + "\n"


@given(st.sampled_from(MODEL_LINES), toml_values)
def test_a_model_profile_with_any_value_replaced_is_accepted_or_names_the_field(
    line: tuple[int, str, str], value: str
) -> None:
    index, path, key = line
    try:
        loads_config(_replaced(MODEL, index, value), ModelProfile, source="model.toml")
    except ConfigError as exc:
        message = str(exc)
        assert message.startswith("model.toml: ")
        # the replaced field is named (a value of the right type may instead break a check
        # between fields, which names the fields it compares)
        if not re.fullmatch(r"[-+]?[0-9.eE]+|nan|-?inf", value):
            assert key in message, (path, value, message)


@given(st.sampled_from(TANK_LINES), toml_values)
def test_a_tank_with_any_value_replaced_is_accepted_or_names_the_field(
    line: tuple[int, str, str], value: str
) -> None:
    index, path, key = line
    try:
        loads_config(_replaced(TANK, index, value), Tank, source="tank.toml")
    except ConfigError as exc:
        assert str(exc).startswith("tank.toml: ")
        if not re.fullmatch(r"[-+]?[0-9.eE]+|nan|-?inf", value):
            assert key in str(exc), (path, value, str(exc))
