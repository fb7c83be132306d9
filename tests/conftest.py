"""Test-wide settings: seeded randomness and hypothesis profiles."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from tests.postgres import PostgresServer, postgres_server

# Deterministic property tests: the same examples every run (CI and laptops alike).
settings.register_profile(
    "tankpilot",
    derandomize=True,
    deadline=None,
    max_examples=int(os.environ.get("TANKPILOT_HYPOTHESIS_EXAMPLES", "100")),
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("tankpilot")


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator; tests that need randomness take it from here."""
    return np.random.default_rng(20261213)


#: Where the figures written for review went (the issue's "figures at report size in the
#: test output"): printed in the terminal summary of every run that wrote some.
REVIEW_DIR_KEY = pytest.StashKey[Path]()


@pytest.fixture(scope="session")
def review_dir(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A directory under pytest's tmp path for figures a person should look at."""
    path = tmp_path_factory.mktemp("figures-for-review")
    request.config.stash[REVIEW_DIR_KEY] = path
    return path


#: The review folders of the suite's xdist workers, as each reported it when it finished.
WORKER_REVIEW_DIRS_KEY = pytest.StashKey[list[Path]]()


def pytest_sessionfinish(session: pytest.Session) -> None:
    """In an xdist worker: hand the review folder to the controller, which prints it."""
    path = session.config.stash.get(REVIEW_DIR_KEY, None)
    workeroutput = getattr(session.config, "workeroutput", None)
    if path is not None and workeroutput is not None:
        workeroutput["review_dir"] = str(path)


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node: Any, error: Any) -> None:
    """In the xdist controller: keep each worker's review folder for the summary."""
    path = getattr(node, "workeroutput", {}).get("review_dir")
    if path is not None:
        node.config.stash.setdefault(WORKER_REVIEW_DIRS_KEY, []).append(Path(path))


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    """``-n auto`` means two workers at most: the real-time tests each keep a virtual boat
    busy, and more of them at once than cores only makes them slower."""
    return min(2, os.cpu_count() or 1)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """How ``make test``'s workers share the tests (``--dist loadgroup``): the tests of one
    file go to one worker, so a module's costly fixture (the failsafe matrix, a rehearsal
    campaign) is made once, not once per worker; the browser tests all share one worker, one
    headless Chromium at a time, as a live page costs about a core."""
    for item in items:
        if item.get_closest_marker("browser") is not None:
            item.add_marker(pytest.mark.xdist_group("browser"))
        else:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::", 1)[0]))


def pytest_terminal_summary(terminalreporter: Any, config: pytest.Config) -> None:
    own = config.stash.get(REVIEW_DIR_KEY, None)
    paths = ([own] if own is not None else []) + config.stash.get(WORKER_REVIEW_DIRS_KEY, [])
    for path in paths:
        names = sorted(str(p.relative_to(path)) for p in path.rglob("*.png"))
        terminalreporter.write_sep("-", "figures at report size, for review")
        terminalreporter.write_line(f"{path}: {', '.join(names)}")


@pytest.fixture(scope="session")
def postgres() -> Iterator[PostgresServer]:
    """One throwaway PostgreSQL server for the session (skipped, saying why, without one);
    each test takes a database of its own from it (``postgres.new_database()``)."""
    with postgres_server() as server:
        yield server


@pytest.fixture(scope="session")
def browser_type_launch_args(browser_type_launch_args: dict[str, Any]) -> dict[str, Any]:
    """Every browser test (pytest-playwright's ``browser`` and ``page``) drives the system
    Chromium, headless, with the bench's flags: one browser per session, one definition."""
    from shore.cli.bench_web import CHROMIUM, FLAGS

    assert CHROMIUM.exists(), "the browser tests drive the system Chromium at /usr/bin/chromium"
    return {**browser_type_launch_args, "executable_path": str(CHROMIUM), "args": FLAGS,
            "headless": True}  # fmt: skip
