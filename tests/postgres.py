"""A throwaway PostgreSQL server for the tests of the shared archive, from Debian's
``postgresql`` package (``.ci/run`` installs it).

The cluster lives in a new temporary folder (``initdb``, trust authentication, no fsync: the
data dies with the test), listens on a Unix socket in that folder only (no TCP port, so it
never collides with anything), and is stopped (``pg_ctl stop -m immediate``) and removed at
the end. PostgreSQL refuses to run as root: as root, the server runs as the ``postgres``
user the package creates. Without the binaries the tests that need it are skipped, saying
which binaries were looked for where.
"""

from __future__ import annotations

import contextlib
import glob
import os
import pwd
import shutil
import subprocess
import tempfile
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

#: Where Debian's package puts the server's programs (one folder per major version).
DEBIAN_BIN_GLOB = "/usr/lib/postgresql/*/bin"
#: The socket's port number: only its file name (``.s.PGSQL.<port>``), there is no TCP.
PORT = 5432
START_TIMEOUT_S = 60


def server_bin() -> Path | None:
    """The folder holding ``initdb`` and ``pg_ctl``: on PATH, else Debian's newest."""
    found = shutil.which("initdb")
    if found and shutil.which("pg_ctl"):
        return Path(os.path.realpath(found)).parent
    folders = sorted(glob.glob(DEBIAN_BIN_GLOB), key=lambda p: int(Path(p).parent.name))
    for folder in reversed(folders):
        if (Path(folder) / "initdb").exists() and (Path(folder) / "pg_ctl").exists():
            return Path(folder)
    return None


@dataclass(frozen=True)
class PostgresServer:
    """A running server: its socket folder, and a new database for each caller."""

    socket_dir: Path
    user: str

    def url(self, database: str) -> str:
        """The SQLAlchemy URL of ``database`` (psycopg 3, over the Unix socket)."""
        return f"postgresql+psycopg://{self.user}@/{database}?host={self.socket_dir}&port={PORT}"

    def new_database(self) -> str:
        """Create an empty database; returns its SQLAlchemy URL."""
        import psycopg

        name = "tp_" + uuid.uuid4().hex[:12]
        with psycopg.connect(
            host=str(self.socket_dir), port=PORT, user=self.user, dbname="postgres",
            autocommit=True,
        ) as conn:  # fmt: skip
            conn.execute(f'CREATE DATABASE "{name}"')
        return self.url(name)


def _as_server_user() -> tuple[str, dict[str, object]]:
    """The user the server runs as, and the Popen arguments that run a program as them."""
    if os.geteuid() != 0:
        return pwd.getpwuid(os.geteuid()).pw_name, {}
    try:
        pg = pwd.getpwnam("postgres")
    except KeyError:
        pytest.skip("running as root and there is no 'postgres' user to run the server as")
    return "postgres", {"user": pg.pw_uid, "group": pg.pw_gid}


@contextlib.contextmanager
def postgres_server() -> Iterator[PostgresServer]:
    """Start a throwaway server; skip (saying why) when PostgreSQL is not installed."""
    binaries = server_bin()
    if binaries is None:
        pytest.skip(
            "PostgreSQL is not installed: no initdb and pg_ctl on PATH or in "
            f"{DEBIAN_BIN_GLOB} (Debian's 'postgresql' package; .ci/run installs it)"
        )
    pytest.importorskip("psycopg", reason="psycopg 3 (the test extra) is not installed")
    user, as_user = _as_server_user()
    folder = Path(tempfile.mkdtemp(prefix="tankpilot-pg-"))
    if as_user:
        os.chown(folder, int(str(as_user["user"])), int(str(as_user["group"])))
    data = folder / "data"
    run = {"cwd": folder, "capture_output": True, "text": True, "check": False, **as_user}
    try:
        init = subprocess.run(  # type: ignore[call-overload]
            [binaries / "initdb", "-D", data, "-U", user, "-A", "trust", "-E", "UTF8",
             "--no-locale", "--no-sync"], timeout=120, **run,
        )  # fmt: skip
        assert init.returncode == 0, f"initdb failed:\n{init.stdout}\n{init.stderr}"
        options = (
            f"-k {folder} -p {PORT} -c listen_addresses='' -c fsync=off "
            "-c synchronous_commit=off -c full_page_writes=off"
        )
        start = subprocess.run(  # type: ignore[call-overload]
            [binaries / "pg_ctl", "-D", data, "-l", folder / "server.log", "-o", options,
             "-w", "-t", str(START_TIMEOUT_S), "start"], timeout=START_TIMEOUT_S + 30, **run,
        )  # fmt: skip
        log = (folder / "server.log").read_text() if (folder / "server.log").exists() else ""
        assert start.returncode == 0, f"pg_ctl start failed:\n{start.stderr}\n{log}"
        try:
            yield PostgresServer(folder, user)
        finally:
            subprocess.run(  # type: ignore[call-overload]
                [binaries / "pg_ctl", "-D", data, "-m", "immediate", "-w", "stop"],
                timeout=60, **run,
            )  # fmt: skip
    finally:
        shutil.rmtree(folder, ignore_errors=True)
