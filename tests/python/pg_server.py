"""A throwaway PostgreSQL server from Debian's ``postgresql`` package, for tests and benches.

``with LocalPostgres() as pg: pg.url`` initialises a cluster in a fresh folder, starts it on
127.0.0.1 at a free port (and a Unix socket in the same folder) and stops and deletes it on
exit. As root it runs the server as the ``postgres`` system user (``initdb`` refuses root)
with a folder that user owns. :meth:`restart` stops and starts it again on the same port, as a
database restarted under a running batch would.
"""

from __future__ import annotations

import glob
import os
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path


def server_bin() -> Path | None:
    """The folder of Debian's PostgreSQL server programs (the newest version), else None."""
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/pg_ctl"), key=_version)
    return Path(found[-1]).parent if found else None


def _version(path: str) -> int:
    try:
        return int(Path(path).parts[-3])
    except ValueError:
        return 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LocalPostgres:
    def __init__(self, user: str = "dualasm"):
        self.bin = server_bin()
        if self.bin is None:
            raise RuntimeError("no PostgreSQL server here (apt-get install postgresql)")
        self.user, self.port = user, _free_port()
        self.root = Path(tempfile.mkdtemp(prefix="dualasm-pg-"))
        self.data = self.root / "data"
        self.url = f"postgresql://{user}@127.0.0.1:{self.port}/postgres"
        self._as = []
        if os.getuid() == 0:  # the server must not run as root: hand the folder over
            shutil.chown(self.root, "postgres", "postgres")
            self._as = ["runuser", "-u", "postgres", "--"]

    def _run(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        return subprocess.run([*self._as, *args], capture_output=True, text=True, check=check,
                              timeout=120)  # fmt: skip

    def start(self) -> LocalPostgres:
        if not self.data.exists():
            self._run(str(self.bin / "initdb"), "-D", str(self.data), "-U", self.user,
                      "-A", "trust", "--no-sync", "-E", "UTF8")  # fmt: skip
        opts = f"-h 127.0.0.1 -p {self.port} -k {self.root} -c fsync=off -c max_connections=64"
        r = self._run(str(self.bin / "pg_ctl"), "-D", str(self.data), "-o", opts, "-w",
                      "-l", str(self.root / "log"), "start", check=False)  # fmt: skip
        if r.returncode != 0:
            log = (self.root / "log").read_text(errors="replace")[-2000:]
            raise RuntimeError(f"PostgreSQL did not start: {r.stderr}{log}")
        return self

    def stop(self, mode: str = "fast") -> None:
        self._run(str(self.bin / "pg_ctl"), "-D", str(self.data), "-m", mode, "-w", "stop",
                  check=False)  # fmt: skip

    def restart(self, down_seconds: float = 0.0) -> None:
        """Stop the server (its connections drop), wait, start it again on the same port."""
        self.stop()
        time.sleep(down_seconds)
        self.start()

    def create_database(self, name: str) -> str:
        """A new empty database; returns its URL."""
        self.psql(f'CREATE DATABASE "{name}"')
        return f"postgresql://{self.user}@127.0.0.1:{self.port}/{name}"

    def psql(self, sql: str, db: str = "postgres") -> str:
        r = subprocess.run(["psql", "-X", "-q", "-At", "-v", "ON_ERROR_STOP=1", "-h", "127.0.0.1",
                            "-p", str(self.port), "-U", self.user, "-d", db, "-c", sql],
                           capture_output=True, text=True, timeout=60)  # fmt: skip
        if r.returncode != 0:
            raise RuntimeError(f"psql {sql!r}: {r.stderr}")
        return r.stdout

    def close(self) -> None:
        self.stop("immediate")
        shutil.rmtree(self.root, ignore_errors=True)

    def __enter__(self) -> LocalPostgres:
        try:
            return self.start()
        except BaseException:
            shutil.rmtree(self.root, ignore_errors=True)
            raise

    def __exit__(self, *exc) -> None:
        self.close()
