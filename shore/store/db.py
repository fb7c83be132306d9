"""The database: an engine for the configured URL, sessions, and the schema at its newest.

SQLite is the embedded default (one file in the data folder) in WAL mode, so the API's
readers never wait for the live writer; any other SQLAlchemy URL works (a lab can point
several tank PCs at one PostgreSQL), since the store writes portable SQL only.

:func:`open_store` runs the Alembic migrations to ``head`` before anything else touches the
database: the schema exists only through its migrations.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from importlib import resources
from pathlib import Path
from typing import Any

from alembic import command
from alembic.config import Config as AlembicConfig
from sqlalchemy import Engine, create_engine, event, inspect, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

#: The migrations shipped in the package.
MIGRATIONS = resources.files("shore.store") / "migrations"


class Store:
    """The engine and its session factory.

    Use ``with store.session() as s:``: committed on a clean exit, rolled back on an error.
    """

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self._sessions = sessionmaker(engine, expire_on_commit=False)

    @contextmanager
    def session(self) -> Iterator[Session]:
        with self._sessions() as s, s.begin():
            yield s

    def new_session(self) -> Session:
        """A session the caller closes (the API's per-request dependency)."""
        return self._sessions()

    def close(self) -> None:
        self.engine.dispose()


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    # WAL: readers and the one writer do not block each other; NORMAL sync is durable at
    # every checkpoint and safe against corruption in WAL mode (SQLite docs, "PRAGMA
    # synchronous"); foreign keys are off by default in SQLite
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA busy_timeout=10000")
    cursor.close()


def make_engine(url: str) -> Engine:
    """An engine for ``url``; an SQLite file's folder is created, and WAL mode is set."""
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite":
        database = parsed.database or ""
        if database and database != ":memory:":
            Path(database).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(url, connect_args={"check_same_thread": False})
        event.listen(engine, "connect", _sqlite_pragmas)
        return engine
    return create_engine(url, pool_pre_ping=True)


#: The PostgreSQL advisory lock the migrations hold (any 64-bit number no other program on
#: the server uses; this one is "tankpilo" in ASCII).
MIGRATION_LOCK = 0x74616E6B70696C6F


def upgrade_to_head(engine: Engine) -> None:
    """Run the shipped migrations up to the newest schema (nothing to do when there).

    On PostgreSQL, where several stations may share one archive and start at once, the
    migrations run under a transaction-level advisory lock: one station migrates, the others
    wait for its commit and then find the schema at head. (Without it, two stations creating
    the same tables in two open transactions wait on each other.) SQLite is one station's
    file; its write lock serialises the migrations by itself.
    """
    with resources.as_file(MIGRATIONS) as folder:
        cfg = AlembicConfig()
        cfg.set_main_option("script_location", str(folder))
        with engine.begin() as connection:
            if connection.dialect.name == "postgresql":
                connection.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": MIGRATION_LOCK})
            cfg.attributes["connection"] = connection
            command.upgrade(cfg, "head")


def open_store(url: str) -> Store:
    """The store at ``url``, its schema migrated to the newest."""
    engine = make_engine(url)
    upgrade_to_head(engine)
    return Store(engine)


def table_names(engine: Engine) -> list[str]:
    """The tables that exist (for the health report and the tests)."""
    return sorted(inspect(engine).get_table_names())
