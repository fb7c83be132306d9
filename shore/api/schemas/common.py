"""What every resource's answers share: errors."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Path, Query
from pydantic import AfterValidator, BaseModel, Field

#: The largest row id or version number the store holds: its ids are 32-bit integers on
#: PostgreSQL (SQLAlchemy's Integer; SQLite's are 64-bit). A larger one in a request is
#: refused as a 422 naming it, not sent to the database, which cannot even compare it.
MAX_ROW_ID = 2**31 - 1
ID_RANGE = f"1 ≤ value ≤ {MAX_ROW_ID}"

PathId = Annotated[int, Path(ge=1, le=MAX_ROW_ID, description=f"an id ({ID_RANGE})")]
"""A row id in a path: a model, tank, run or preview job, or a version number."""
QueryId = Annotated[int, Query(ge=1, le=MAX_ROW_ID, description=f"an id ({ID_RANGE})")]
"""A row id or version number in a query."""
BodyId = Annotated[int, Field(ge=1, le=MAX_ROW_ID, description=f"an id ({ID_RANGE})")]
"""A row id or version number in a JSON body."""


def _storable(text: str) -> str:
    if "\x00" in text:
        raise ValueError(
            "holds a NUL character (\\x00), which the archive cannot store "
            "(PostgreSQL's text has none; allowed: any other character)"
        )
    return text


StoredText = Annotated[str, AfterValidator(_storable)]
"""Free text the store keeps as it is (notes, comments): any character but NUL."""


class ProblemOut(BaseModel):
    """One thing wrong with a request: the field, its value, what is wrong, what is allowed
    (as ``tankpilot check`` says it)."""

    field: str
    value: Any = None
    message: str
    allowed: str = ""


class ErrorOut(BaseModel):
    """Every error answer: ``detail`` in words; for 422 each problem too."""

    detail: str
    problems: list[ProblemOut] = []
