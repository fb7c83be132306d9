"""The common base of every configuration schema: strict, immutable, finite."""

from __future__ import annotations

import types
from typing import Any, Union, get_args, get_origin

from pydantic import BaseModel, ConfigDict, model_validator


def _is_number(annotation: Any) -> bool:
    """``float``, ``int``, or either of them or None (not ``bool``, itself an int)."""
    if annotation in (float, int):
        return True
    if get_origin(annotation) in (Union, types.UnionType):
        args = [a for a in get_args(annotation) if a is not type(None)]
        return bool(args) and all(a in (float, int) for a in args)
    return False


class ConfigModel(BaseModel):
    """Base for configuration sections.

    - unknown keys are errors (a typo must not silently fall back to a default);
    - NaN and ±inf are refused for every float;
    - ``true``/``false`` is refused for a number (pydantic would read it as 1 or 0);
    - values are frozen once validated (a changed setting is a new, re-validated object, see
      :func:`shared.protocol.params.set_params`).
    """

    model_config = ConfigDict(
        extra="forbid",
        allow_inf_nan=False,
        frozen=True,
        validate_default=True,
        str_strip_whitespace=True,
        use_attribute_docstrings=True,
    )

    @model_validator(mode="before")
    @classmethod
    def _no_boolean_numbers(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for name, info in cls.model_fields.items():
                value = data.get(info.alias or name)
                if isinstance(value, bool) and _is_number(info.annotation):
                    word = "true" if value else "false"
                    raise ValueError(f"{name} = {word}: must be a number, not true or false")
        return data
