"""A throwaway PostgreSQL server for tests: ``initdb`` and ``pg_ctl`` from the OS packages, a data folder and a unix
socket in a fresh temporary folder, no TCP port, trust authentication, stopped and removed afterwards.

The server binaries are looked up in ``$SOCIALTRACK_PG_BIN``, beside ``initdb`` on the ``PATH``, then in Debian's
``/usr/lib/postgresql/<version>/bin`` (``apt-get install postgresql``; ``.ci/run`` installs it where it is missing).
PostgreSQL refuses to run as root, so as root the server runs as the ``postgres`` user (``runuser``).
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

PORT = 5432
"""Names the socket file (``.s.PGSQL.5432``) in the server's own folder; no TCP port is opened."""


def server_binaries() -> Path | None:
    """The folder holding ``initdb``, ``pg_ctl`` and ``postgres``, or ``None`` when none is found."""
    folders = []
    if os.environ.get("SOCIALTRACK_PG_BIN"):
        folders.append(Path(os.environ["SOCIALTRACK_PG_BIN"]))
    on_path = shutil.which("initdb")
    if on_path:
        folders.append(Path(on_path).resolve().parent)

    def version(p: Path) -> float:
        try:
            return float(p.parent.name)
        except ValueError:
            return -1.0

    folders += sorted(Path("/usr/lib/postgresql").glob("*/bin"), key=version, reverse=True)
    for folder in folders:
        if all((folder / name).is_file() for name in ("initdb", "pg_ctl", "postgres")):
            return folder
    return None


def _as_server_user(argv: list[str]) -> list[str]:
    if os.geteuid() != 0:
        return argv
    runuser = shutil.which("runuser")
    if runuser:
        return [runuser, "-u", "postgres", "--", *argv]
    return ["su", "postgres", "-s", "/bin/sh", "-c", shlex.join(argv)]


@dataclass
class PostgresServer:
    """A running server: ``url(db)`` creates database ``db`` and returns its SQLAlchemy URL (psycopg driver)."""

    folder: Path
    bin: Path

    def _run(self, *argv: str, timeout: float = 120) -> None:
        done = subprocess.run(_as_server_user([str(self.bin / argv[0]), *argv[1:]]), capture_output=True, text=True,
                              timeout=timeout)
        if done.returncode != 0:
            raise RuntimeError(f"{argv[0]} failed ({done.returncode}): {done.stdout}{done.stderr}")

    def start(self) -> None:
        self._run("initdb", "-D", str(self.folder / "data"), "-U", "postgres", "--auth=trust", "-E", "UTF8",
                  "--no-sync")
        opts = f"-k {self.folder} -p {PORT} -c listen_addresses='' -c fsync=off -c max_connections=60"
        self._run("pg_ctl", "-D", str(self.folder / "data"), "-l", str(self.folder / "server.log"), "-w", "-t", "60",
                  "-o", opts, "start")

    def stop(self) -> None:
        self._run("pg_ctl", "-D", str(self.folder / "data"), "-m", "immediate", "-w", "stop")

    def url(self, db: str) -> str:
        import psycopg

        with psycopg.connect(host=str(self.folder), port=PORT, user="postgres", dbname="postgres",
                             autocommit=True) as conn:
            conn.execute(f'CREATE DATABASE "{db}"')
        return f"postgresql+psycopg://postgres@/{db}?host={self.folder}&port={PORT}"

    def log(self) -> str:
        path = self.folder / "server.log"
        return path.read_text(errors="replace") if path.is_file() else ""


def start_server() -> PostgresServer:
    """Start a server in a fresh temporary folder (``stop_server`` removes it). ``RuntimeError`` when no binaries
    are found or the server does not start."""
    binaries = server_binaries()
    if binaries is None:
        raise RuntimeError("no PostgreSQL server binaries (initdb, pg_ctl, postgres) found: apt-get install "
                           "postgresql, or set SOCIALTRACK_PG_BIN")
    folder = Path(tempfile.mkdtemp(prefix="socialtrack-pg-"))
    if os.geteuid() == 0:
        shutil.chown(folder, "postgres", "postgres")
    server = PostgresServer(folder, binaries)
    try:
        server.start()
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    return server


def stop_server(server: PostgresServer) -> None:
    try:
        server.stop()
    finally:
        shutil.rmtree(server.folder, ignore_errors=True)
