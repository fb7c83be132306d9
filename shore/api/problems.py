"""Errors as answers: every refusal is JSON ``{"detail": "...", "problems": [...]}``.

- ``shared.config.ConfigError`` (a bad profile, tank, run setting, setpoint), and a request
  that does not match its schema: 422, each problem named as ``tankpilot check`` names it;
- ``shore.store.NotFoundError``: 404;
- ``shore.store.ConflictError``, ``shore.runs.errors.RunStateError``: 409;
- ``shore.runs.errors.BoatRefused``: 409, the boat's reason in words;
- ``shore.runs.errors.LinkUnavailable``: 503, the reason; nothing was queued;
- ``shore.twin.ports.TwinUnavailable`` (no twin given), ``shore.twin.jobs.PreviewBusy``: 503.
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from shared.config import ConfigError, ConfigProblem
from shared.config.errors import problem_from_error
from shared.json_values import clean_json
from shore.runs.errors import BoatRefused, LinkUnavailable, RunStateError
from shore.store.errors import ConflictError, NotFoundError
from shore.twin.jobs import PreviewBusy
from shore.twin.ports import TwinUnavailable

log = logging.getLogger("shore.api")


def problem_json(p: ConfigProblem) -> dict[str, Any]:
    """A problem as the answers carry it: field, value, message, allowed."""
    value = p.value if isinstance(p.value, str | int | float | bool | None) else repr(p.value)
    return {
        "field": p.field,
        "value": clean_json(value),
        "message": p.message,
        "allowed": p.allowed,
    }


def _answer(status: int, detail: str, problems: list[ConfigProblem] | None = None) -> JSONResponse:
    body: dict[str, Any] = {"detail": detail}
    if problems is not None:
        body["problems"] = [problem_json(p) for p in problems]
    return JSONResponse(body, status_code=status)


def install(app: FastAPI) -> None:
    """Register the handlers on ``app``."""

    @app.exception_handler(ConfigError)
    async def _config(_r: Request, exc: ConfigError) -> JSONResponse:
        return _answer(422, str(exc), list(exc.problems))

    @app.exception_handler(RequestValidationError)
    async def _validation(_r: Request, exc: RequestValidationError) -> JSONResponse:
        problems = []
        for err in exc.errors():
            loc = [str(p) for p in err.get("loc", ()) if p not in ("body", "query", "path")]
            problems.append(problem_from_error(err, ".".join(loc)))
        return _answer(422, str(ConfigError("request", problems)), problems)

    @app.exception_handler(NotFoundError)
    async def _not_found(_r: Request, exc: NotFoundError) -> JSONResponse:
        return _answer(404, str(exc))

    @app.exception_handler(ConflictError)
    async def _conflict(_r: Request, exc: ConflictError) -> JSONResponse:
        return _answer(409, str(exc))

    @app.exception_handler(RunStateError)
    async def _state(_r: Request, exc: RunStateError) -> JSONResponse:
        return _answer(409, str(exc))

    @app.exception_handler(BoatRefused)
    async def _refused(r: Request, exc: BoatRefused) -> JSONResponse:
        log.warning("%s %s: the boat refused: %s", r.method, r.url.path, exc)
        return _answer(409, f"the boat refused: {exc}")

    @app.exception_handler(LinkUnavailable)
    async def _down(r: Request, exc: LinkUnavailable) -> JSONResponse:
        log.warning("%s %s: %s", r.method, r.url.path, exc)
        return _answer(503, f"{exc}; nothing was sent and nothing is queued")

    @app.exception_handler(TwinUnavailable)
    async def _no_twin(_r: Request, exc: TwinUnavailable) -> JSONResponse:
        return _answer(503, str(exc))

    @app.exception_handler(PreviewBusy)
    async def _busy(_r: Request, exc: PreviewBusy) -> JSONResponse:
        return _answer(503, str(exc))
