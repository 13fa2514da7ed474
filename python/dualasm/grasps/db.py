"""The persistent grasp database: an embedded SQLite file any process on the cell can open.

Schema (version :data:`SCHEMA_VERSION`, applied by the migrations in :data:`MIGRATIONS`
and recorded in ``schema_migrations``; ``PRAGMA user_version`` mirrors it and
``PRAGMA application_id`` marks the file as a dualasm grasp DB):

- ``parts``: one row per mesh geometry (``mesh_sha256`` unique), with its name, unit,
  bounding box and centre of mass (float64 BLOBs of 6 and 3 values, m) and volume (m^3).
- ``hands``: name, jaw range and pad size (REAL, m) and the full parameters (JSON) under
  their sha256.
- ``grasp_sets``: part, hand, settings sha256 (+ the settings as JSON), seed, status,
  message, creation time (unix s), counts and planning time; unique per
  (part, hand, settings sha256).
- ``grasps``: one row per grasp, ``rank`` 0 = best: ``pose`` (16 float64, row-major
  ``T_part_tcp``, m), ``width`` REAL m, ``contacts`` / ``normals`` (6 float64 each: +y
  finger then -y finger), ``score`` and its three terms REAL, the two facet indices.

All BLOBs are little-endian float64, so values round-trip bit-exactly. The file runs in
WAL mode with a busy timeout; a set is written in one ``BEGIN IMMEDIATE`` transaction,
so it appears whole or not at all, and concurrent writers queue instead of failing.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import sqlite3
import stat
import time
import urllib.parse
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from .._core import InputError

#: Current schema version.
SCHEMA_VERSION = 1
#: ``PRAGMA application_id`` of a dualasm grasp DB ("DAGR").
APPLICATION_ID = 0x44414752
#: Environment variable naming the default database file.
ENV_VAR = "DUALASM_GRASP_DB"


class GraspDBError(InputError):
    """The grasp database file cannot be used: not a regular file, not SQLite, another
    application's, corrupt (rows included), written by a newer dualasm, or read-only when
    asked to write. The file is never modified when this is raised."""


_FILE_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def check_db_path(path: str | PathLike) -> Path:
    """``path`` (``~`` expanded) if it can name a grasp DB file: an existing regular file
    (symlinks followed) or a path that does not exist yet. Raises :class:`GraspDBError`
    naming the path and what it is otherwise (a directory, a FIFO, a device, a socket, a
    path under a file), without opening it: a FIFO would block the open forever."""
    if not isinstance(path, (str, PathLike)):
        raise GraspDBError(f"grasp DB path must be a path or a URL, got {type(path).__name__}")
    p = Path(path).expanduser()
    if "\x00" in str(p):
        raise GraspDBError(f"grasp DB path {str(p)!r} contains a NUL byte")
    try:
        st = os.stat(p)
    except FileNotFoundError:
        return p
    except NotADirectoryError:
        raise GraspDBError(f"grasp DB path {p}: a parent of it is not a directory") from None
    except OSError as e:
        raise GraspDBError(f"grasp DB path {p}: cannot examine it ({e.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        kind = next((k for test, k in _FILE_KINDS if test(st.st_mode)), "not a regular file")
        raise GraspDBError(f"grasp DB path {p} is {kind}, not a file")
    return p


MIGRATIONS: list[tuple[int, str, str]] = [
    (
        1,
        "initial schema: parts, hands, grasp_sets, grasps",
        """
        CREATE TABLE parts (
            id INTEGER PRIMARY KEY,
            name TEXT NOT NULL,
            mesh_sha256 TEXT NOT NULL UNIQUE,
            unit REAL NOT NULL,
            n_vertices INTEGER NOT NULL,
            n_faces INTEGER NOT NULL,
            bbox BLOB NOT NULL,
            center_mass BLOB NOT NULL,
            volume REAL NOT NULL,
            source_path TEXT NOT NULL
        );
        CREATE TABLE hands (
            id INTEGER PRIMARY KEY,
            name TEXT NOT NULL,
            params_sha256 TEXT NOT NULL UNIQUE,
            max_width REAL NOT NULL,
            min_width REAL NOT NULL,
            pad_length REAL NOT NULL,
            pad_width REAL NOT NULL,
            params_json TEXT NOT NULL
        );
        CREATE TABLE grasp_sets (
            id INTEGER PRIMARY KEY,
            part_id INTEGER NOT NULL REFERENCES parts(id) ON DELETE CASCADE,
            hand_id INTEGER NOT NULL REFERENCES hands(id) ON DELETE CASCADE,
            settings_sha256 TEXT NOT NULL,
            settings_json TEXT NOT NULL,
            planner_version INTEGER NOT NULL,
            seed INTEGER NOT NULL,
            status TEXT NOT NULL,
            message TEXT NOT NULL,
            created_at REAL NOT NULL,
            n_grasps INTEGER NOT NULL,
            n_poses INTEGER NOT NULL,
            planning_time REAL NOT NULL,
            stats_json TEXT NOT NULL,
            UNIQUE (part_id, hand_id, settings_sha256)
        );
        CREATE TABLE grasps (
            set_id INTEGER NOT NULL REFERENCES grasp_sets(id) ON DELETE CASCADE,
            rank INTEGER NOT NULL,
            pose BLOB NOT NULL,
            width REAL NOT NULL,
            contacts BLOB NOT NULL,
            normals BLOB NOT NULL,
            score REAL NOT NULL,
            score_area REAL NOT NULL,
            score_com REAL NOT NULL,
            score_margin REAL NOT NULL,
            facet_a INTEGER NOT NULL,
            facet_b INTEGER NOT NULL,
            PRIMARY KEY (set_id, rank)
        ) WITHOUT ROWID;
        """,
    ),
]

_F8 = np.dtype("<f8")

#: (st_dev, st_ino) → connections this process holds to that DB file. SQLite's locks are
#: POSIX locks, which the OS drops when the process closes *any* descriptor of the file: so
#: the file is read by Python (the header check) only while no connection holds it.
_OPEN_FILES: dict[tuple[int, int], int] = {}


def is_url(location) -> bool:
    """True if ``location`` names a PostgreSQL database (``postgresql://`` or
    ``postgres://``) rather than an SQLite file."""
    return isinstance(location, str) and location.startswith(("postgresql://", "postgres://"))


def default_location() -> str | Path:
    """``$DUALASM_GRASP_DB`` (a file path or a PostgreSQL URL), else :func:`default_path`."""
    env = os.environ.get(ENV_VAR)
    return env if is_url(env) else default_path()


def check_location(location) -> None:
    """Refuse an unusable grasp DB before any work: a file path as :func:`check_db_path`
    does; a PostgreSQL URL by connecting and checking that the database is a dualasm grasp
    DB (or empty). Raises :class:`GraspDBError`."""
    location = default_location() if location is None else location
    if is_url(location):
        GraspDB(location).close()
    else:
        check_db_path(location)


def default_path() -> Path:
    """The default SQLite file: ``$DUALASM_GRASP_DB`` (when it is not a URL), else
    ``$XDG_CACHE_HOME/dualasm/grasps.sqlite``, else ``~/.cache/dualasm/grasps.sqlite``."""
    env = os.environ.get(ENV_VAR)
    if env and not is_url(env):
        return Path(env).expanduser()
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache).expanduser() / "dualasm" / "grasps.sqlite"


@dataclass(frozen=True)
class GraspSetInfo:
    """One row of :meth:`GraspDB.list`: a stored set without its grasps."""

    set_id: int
    part_name: str
    mesh_sha256: str
    hand_name: str
    hand_sha256: str
    settings_sha256: str
    status: str
    n_grasps: int
    created_at: float
    planning_time: float


class GraspDB:
    """A grasp database file (created if absent; see the module doc for the schema).

    ``path`` may also be a PostgreSQL URL (``postgresql://user@host:port/db``; see
    :class:`dualasm.grasps.db_postgres.PostgresGraspDB`): the same schema, keys and checks
    on a server many machines share. ``GraspDB(url)`` returns one.

    ``path`` defaults to :func:`default_path`. ``timeout`` (s) is how long a writer waits
    for another process's transaction. Use as a context manager or call :meth:`close`.
    Raises :class:`GraspDBError` when the file is not a usable grasp database: not a
    regular file (a directory, FIFO, device: refused before opening), not SQLite, another
    application's, newer, or (on :meth:`load`) a corrupt row, naming the set and field.

    ``readonly``: None (default) opens the file read-only when this process cannot write
    it or its folder (a shared, read-only cache); True always does. Reading (:meth:`list`,
    :meth:`load`, :meth:`get`, :meth:`export`) then works as usual, while :meth:`put`,
    :meth:`delete` and planning in :meth:`get_or_plan` raise :class:`GraspDBError` saying
    the file is read-only (:attr:`readonly_reason` says why).
    """

    #: The statement that opens a write transaction (SQLite: take the write lock at once,
    #: so concurrent writers queue instead of failing on upgrade).
    _BEGIN = "BEGIN IMMEDIATE"

    def __new__(cls, path=None, **kwargs):
        if cls is GraspDB and is_url(default_location() if path is None else path):
            from .db_postgres import PostgresGraspDB

            cls = PostgresGraspDB
        return super().__new__(cls)

    def __init__(
        self,
        path: str | PathLike | None = None,
        *,
        timeout: float = 30.0,
        readonly: bool | None = None,
    ):
        self.path = check_db_path(path if path is not None else default_path())
        self._check_header()
        if readonly is None:
            why = self._why_not_writable()
        else:
            why = "opened with readonly=True" if readonly else None
        #: Why the file was opened read-only (None: it is writable). Reads work either way;
        #: writes (:meth:`put`, :meth:`delete`, planning in :meth:`get_or_plan`) raise
        #: :class:`GraspDBError`.
        self.readonly_reason: str | None = why
        if why is None:
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise GraspDBError(
                    f"{self.path}: cannot create the grasp DB's folder {self.path.parent} "
                    f"({e.strerror})"
                ) from None
        elif not self.path.exists():
            raise GraspDBError(
                f"{self.path}: no grasp DB there, and it cannot be created ({why}); pass "
                f"another path or set {ENV_VAR}"
            )
        try:
            self._conn = self._connect(timeout)
        except sqlite3.Error as e:
            raise GraspDBError(f"{self.path}: cannot open the grasp DB ({e})") from None
        try:
            with self._errors("open"):
                self._conn.execute(f"PRAGMA busy_timeout = {int(timeout * 1000)}")
                if self.readonly:
                    self._prepare_readonly(timeout)
                else:
                    self._retry_while_locked(self._prepare, timeout)
        except BaseException:
            self._conn.close()
            raise
        self._key = self._file_key()
        if self._key is not None:
            _OPEN_FILES[self._key] = _OPEN_FILES.get(self._key, 0) + 1

    @property
    def readonly(self) -> bool:
        """True when the file was opened read-only (see :attr:`readonly_reason`)."""
        return self.readonly_reason is not None

    def _why_not_writable(self) -> str | None:
        """Why this process cannot write the DB file (None if it can). SQLite in WAL mode
        needs to write the file and to create ``-wal`` / ``-shm`` files beside it."""
        p = self.path
        if p.exists():
            if not os.access(p, os.W_OK):
                return f"the file {p} is not writable"
            if not os.access(p.parent, os.W_OK | os.X_OK):
                return f"its folder {p.parent} is not writable"
            return None
        folder = p.parent
        while not folder.exists() and folder != folder.parent:
            folder = folder.parent
        if not folder.is_dir():
            return f"{folder} is not a directory"
        if not os.access(folder, os.W_OK | os.X_OK):
            return f"the folder {folder} is not writable"
        return None

    def _uri(self, **params: str) -> str:
        query = urllib.parse.urlencode(params)
        return f"file:{urllib.parse.quote(str(self.path.absolute()))}?{query}"

    def _connect(self, timeout: float) -> sqlite3.Connection:
        kw = dict(timeout=timeout, isolation_level=None, check_same_thread=False)
        if not self.readonly:
            return sqlite3.connect(str(self.path), **kw)
        return sqlite3.connect(self._uri(mode="ro"), uri=True, **kw)

    def _prepare_readonly(self, timeout: float) -> None:
        """Check a file opened read-only. A WAL file whose ``-shm`` cannot be created (a
        read-only folder) reads only as ``immutable``, which is safe when no ``-wal`` file
        holds uncheckpointed transactions."""
        try:
            self._conn.execute("SELECT count(*) FROM sqlite_master").fetchone()
        except sqlite3.OperationalError as e:
            wal = Path(f"{self.path}-wal")
            if wal.exists() and wal.stat().st_size > 0:
                raise GraspDBError(
                    f"{self.path} is read-only ({self.readonly_reason}) and its write-ahead "
                    f"log {wal} holds transactions SQLite cannot read without writing ({e}); "
                    "open it once where it is writable, or copy the file with its -wal"
                ) from None
            self._conn.close()
            kw = dict(timeout=timeout, isolation_level=None, check_same_thread=False)
            self._conn = sqlite3.connect(self._uri(mode="ro", immutable="1"), uri=True, **kw)
        self._check_foreign()
        version = self._conn.execute("PRAGMA user_version").fetchone()[0]
        if version > SCHEMA_VERSION:
            raise GraspDBError(
                f"{self.path}: grasp DB schema version {version} is newer than this dualasm "
                f"supports ({SCHEMA_VERSION}); upgrade dualasm or use another file"
            )
        if version < SCHEMA_VERSION:
            what = "empty (not yet a grasp DB)" if version == 0 else f"at schema {version}"
            raise GraspDBError(
                f"{self.path} is read-only ({self.readonly_reason}) and {what}; it needs "
                f"writing to become a schema {SCHEMA_VERSION} grasp DB: make it writable or "
                f"pass another path or set {ENV_VAR}"
            )

    def _require_writable(self, what: str) -> None:
        if self.readonly:
            raise GraspDBError(
                f"{self.path} is read-only ({self.readonly_reason}): cannot {what}; make it "
                f"writable, or pass another path or set {ENV_VAR}"
            )

    def _prepare(self) -> None:
        self._check_foreign()
        mode = self._conn.execute("PRAGMA journal_mode = WAL").fetchone()[0]
        if str(mode).lower() != "wal":
            raise GraspDBError(f"{self.path}: cannot switch to WAL mode (got {mode})")
        self._conn.execute("PRAGMA synchronous = NORMAL")
        self._conn.execute("PRAGMA foreign_keys = ON")
        self._migrate()

    @staticmethod
    def _retry_while_locked(step, timeout: float) -> None:
        """``step()`` again while SQLite says "database is locked": processes opening a new
        file at once race for the switch to WAL, which SQLite does not wait for."""
        deadline = time.monotonic() + timeout
        delay = 0.005
        while True:
            try:
                return step()
            except sqlite3.OperationalError as e:
                if "locked" not in str(e) or time.monotonic() + delay > deadline:
                    raise
            time.sleep(delay)
            delay = min(2 * delay, 0.2)

    # ------------------------------------------------------------------ life cycle
    def close(self) -> None:
        """Close the connection (idempotent)."""
        key, self._key = getattr(self, "_key", None), None
        if key is not None:
            left = _OPEN_FILES.get(key, 1) - 1
            if left > 0:
                _OPEN_FILES[key] = left
            else:
                _OPEN_FILES.pop(key, None)
        self._conn.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()

    def __enter__(self) -> GraspDB:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"GraspDB({str(self.path)!r})"

    # ------------------------------------------------------------------ opening checks
    def _file_key(self) -> tuple[int, int] | None:
        try:
            st = os.stat(self.path)
        except OSError:
            return None
        return st.st_dev, st.st_ino

    def _check_header(self) -> None:
        """Refuse a non-empty file that is not SQLite before SQLite touches it (skipped while
        this process holds a connection to it: checked then, and reading it now would drop
        that connection's locks)."""
        if _OPEN_FILES.get(self._file_key(), 0) > 0:
            return
        try:
            with open(self.path, "rb") as f:
                head = f.read(16)
        except FileNotFoundError:
            return
        except OSError as e:
            raise GraspDBError(f"{self.path}: cannot read the grasp DB ({e})") from None
        if head and head != b"SQLite format 3\x00":
            raise GraspDBError(
                f"{self.path} is not a grasp database (not an SQLite file: it starts with "
                f"{head[:8]!r}); left untouched: move it away, or pass another path or "
                f"set {ENV_VAR}"
            )

    def _check_foreign(self) -> None:
        app_id, tables = self._identity()
        if app_id == APPLICATION_ID:
            return
        if app_id != 0 or tables:
            raise GraspDBError(
                f"{self.path} is an SQLite database of another application (application_id "
                f"{app_id:#x}, tables {sorted(tables)[:6]}), not a dualasm grasp DB; left "
                f"untouched: pass another path or set {ENV_VAR}"
            )

    def _identity(self) -> tuple[int, list[str]]:
        """(application_id, table names), both from one snapshot: read separately, another
        process creating the file can commit in between (no id yet, but its tables)."""
        own = not self._conn.in_transaction
        if own:
            self._conn.execute("BEGIN")
        try:
            tables = [r[0] for r in self._conn.execute("SELECT name FROM sqlite_master")]
            app_id = self._conn.execute("PRAGMA application_id").fetchone()[0]
        finally:
            if own:
                self._conn.execute("COMMIT")
        return app_id, tables

    def _migrate(self) -> None:
        version = self._conn.execute("PRAGMA user_version").fetchone()[0]
        if version > SCHEMA_VERSION:
            raise GraspDBError(
                f"{self.path}: grasp DB schema version {version} is newer than this dualasm "
                f"supports ({SCHEMA_VERSION}); upgrade dualasm or use another file"
            )
        if version == SCHEMA_VERSION:
            return
        with self._transaction():
            version = self._conn.execute("PRAGMA user_version").fetchone()[0]
            if version == 0:
                self._check_foreign()  # another process may have created it meanwhile
                self._conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
                self._conn.execute(
                    "CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY "
                    "KEY, description TEXT NOT NULL, applied_at REAL NOT NULL)"
                )
            for v, desc, sql in MIGRATIONS:
                if v <= version:
                    continue
                for stmt in sql.split(";"):
                    if stmt.strip():
                        self._conn.execute(stmt)
                self._conn.execute(
                    "INSERT INTO schema_migrations VALUES (?, ?, ?)", (v, desc, time.time())
                )
                self._conn.execute(f"PRAGMA user_version = {v}")

    @contextlib.contextmanager
    def _errors(self, what: str):
        try:
            yield
        except sqlite3.DatabaseError as e:
            msg = str(e)
            if "readonly" in msg:
                raise GraspDBError(
                    f"{self.path} is read-only ({msg}) while trying to {what}; make it "
                    f"writable, or pass another path or set {ENV_VAR}"
                ) from None
            if "not a database" in msg or "malformed" in msg or "corrupt" in msg:
                raise GraspDBError(
                    f"{self.path} is not a usable grasp database ({msg}) while trying to "
                    f"{what}; left untouched: move it away, or pass another path or set "
                    f"{ENV_VAR}"
                ) from None
            raise GraspDBError(f"{self.path}: grasp DB error while trying to {what}: {msg}") from e
        except UnicodeDecodeError as e:  # a TEXT value (a table name too) that is not UTF-8
            raise GraspDBError(
                f"{self.path} is not a usable grasp database (a text value is not UTF-8: {e}) "
                f"while trying to {what}; left untouched: move it away, or pass another path "
                f"or set {ENV_VAR}"
            ) from None

    @contextlib.contextmanager
    def _transaction(self):
        self._conn.execute(self._BEGIN)
        try:
            yield
        except BaseException:
            self._conn.execute("ROLLBACK")
            raise
        self._conn.execute("COMMIT")

    def check(self) -> None:
        """Run SQLite's integrity check; raise :class:`GraspDBError` if it fails."""
        with self._errors("check integrity"):
            rows = [r[0] for r in self._conn.execute("PRAGMA integrity_check")]
        if rows != ["ok"]:
            raise GraspDBError(f"{self.path}: integrity check failed: {rows[:5]}")

    # ------------------------------------------------------------------ queries
    def get(self, mesh, *, hand=None, settings=None, unit: float = 1.0):
        """The stored :class:`GraspSet` for (mesh geometry, hand, settings), else None.

        ``mesh`` / ``unit`` as for :func:`dualasm.plan_grasps` (a loaded ``Part`` too).
        """
        from ..hand import Hand, as_hand
        from .part import load_part
        from .planner import GraspPlannerSettings

        part = load_part(mesh, unit=unit)
        hand = Hand.robotiq_2f85() if hand is None else as_hand(hand)
        settings = GraspPlannerSettings() if settings is None else settings
        return self._find(part.mesh_sha256, hand.params_sha256, settings.sha256)

    def _find(self, mesh_sha256: str, hand_sha256: str, settings_sha256: str):
        with self._errors("look up a grasp set"):
            row = self._conn.execute(
                "SELECT s.id FROM grasp_sets s JOIN parts p ON p.id = s.part_id "
                "JOIN hands h ON h.id = s.hand_id WHERE p.mesh_sha256 = ? AND "
                "h.params_sha256 = ? AND s.settings_sha256 = ?",
                (mesh_sha256, hand_sha256, settings_sha256),
            ).fetchone()
        return None if row is None else self.load(row[0])

    def get_or_plan(
        self,
        mesh,
        *,
        hand=None,
        settings=None,
        unit: float = 1.0,
        name: str | None = None,
        force: bool = False,
        workers: int = 1,
        progress=None,
        termination=None,
    ):
        """The stored set for (mesh, hand, settings) if there is one and not ``force``;
        otherwise plan it with :func:`dualasm.plan_grasps` (within ``termination``, a
        :class:`dualasm.Termination`), store it and return it.

        The returned set's ``cached`` says which happened. Infeasible parts (no grasps) are
        stored too, so they are not replanned either; a set cut short by the termination
        (status ``TIMEOUT`` / ``CANCELLED``) is returned but not stored.
        """
        from ..hand import Hand, as_hand
        from .part import load_part
        from .planner import GraspPlannerSettings, GraspStatus, plan_grasps

        part = load_part(mesh, unit=unit, name=name)
        hand = Hand.robotiq_2f85() if hand is None else as_hand(hand)
        settings = GraspPlannerSettings() if settings is None else settings
        key = (part.mesh_sha256, hand.params_sha256, settings.sha256)
        if not force and (found := self._find(*key)) is not None:
            return found
        self._require_writable(f"store the grasps planned for part {part.name!r}")
        # One process plans a key at a time; the others wait and load its set, so workers
        # starting on the same new part at once plan it once.
        with self._plan_lock("/".join(key), termination):
            if not force and (found := self._find(*key)) is not None:
                return found
            t0 = time.perf_counter()
            gs = plan_grasps(
                part, hand=hand, settings=settings, workers=workers, progress=progress,
                termination=termination,
            )  # fmt: skip
            gs.timings.setdefault("total", time.perf_counter() - t0)
            if gs.status in (GraspStatus.TIMEOUT, GraspStatus.CANCELLED):
                return gs  # depends on the machine's speed: not a result to cache
            self.put(gs, part=part, hand=hand)
        return gs

    @contextlib.contextmanager
    def _plan_lock(self, key: str, termination=None):
        """Hold the lock for planning ``key``: a byte-range lock (one byte per key hash) on
        a file beside the DB, which the OS releases if the process dies. Waits until it is
        free or ``termination`` fires (then the caller plans, and its planner stops at once);
        without a usable lock file it does not lock."""
        offset = int.from_bytes(hashlib.sha256(key.encode()).digest()[:4], "little")
        try:
            fd = os.open(f"{self.path}-planlock", os.O_RDWR | os.O_CREAT, 0o666)
        except OSError:
            yield
            return
        try:
            while True:
                try:
                    fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB, 1, offset)
                    break
                except (BlockingIOError, PermissionError):  # held by another process
                    if termination is not None and termination.should_stop():
                        break
                    time.sleep(0.05)
                except OSError:  # a file system without locks: plan without
                    break
            yield
        finally:
            os.close(fd)  # closing drops the lock

    def put(self, grasp_set, *, part, hand) -> int:
        """Store ``grasp_set`` (planned for ``part`` and ``hand``) in one transaction,
        replacing a set with the same key. Returns its set id (also set on the object)."""
        gs = grasp_set
        self._require_writable("store a grasp set")
        if gs.mesh_sha256 != part.mesh_sha256 or gs.hand_sha256 != hand.params_sha256:
            raise InputError("put(): the grasp set was not planned for this part and hand")
        n = len(gs)
        poses = np.ascontiguousarray(gs.poses, dtype=_F8).reshape(n, 16)
        contacts = np.ascontiguousarray(gs.contacts, dtype=_F8).reshape(n, 6)
        normals = np.ascontiguousarray(gs.normals, dtype=_F8).reshape(n, 6)
        bbox = np.ascontiguousarray(part.bounds, dtype=_F8).tobytes()
        com = np.ascontiguousarray(part.center_mass, dtype=_F8).tobytes()
        planning_time = float(gs.timings.get("total", sum(gs.timings.values())))
        with self._errors("store a grasp set"), self._transaction():
            c = self._conn
            c.execute(
                "INSERT INTO parts (name, mesh_sha256, unit, n_vertices, n_faces, bbox, "
                "center_mass, volume, source_path) VALUES (?,?,?,?,?,?,?,?,?) "
                "ON CONFLICT(mesh_sha256) DO UPDATE SET name = excluded.name, "
                "source_path = CASE WHEN excluded.source_path != '' THEN excluded.source_path "
                "ELSE parts.source_path END",
                (
                    part.name,
                    part.mesh_sha256,
                    part.unit,
                    len(part.vertices),
                    len(part.faces),
                    bbox,
                    com,
                    part.volume,
                    part.source_path,
                ),
            )
            part_id = c.execute(
                "SELECT id FROM parts WHERE mesh_sha256 = ?", (part.mesh_sha256,)
            ).fetchone()[0]
            c.execute(
                "INSERT INTO hands (name, params_sha256, max_width, min_width, pad_length, "
                "pad_width, params_json) VALUES (?,?,?,?,?,?,?) "
                "ON CONFLICT(params_sha256) DO NOTHING",
                (
                    hand.name,
                    hand.params_sha256,
                    hand.max_width,
                    hand.min_width,
                    hand.pad_length,
                    hand.pad_width,
                    json.dumps(hand.params(), sort_keys=True),
                ),
            )
            hand_id = c.execute(
                "SELECT id FROM hands WHERE params_sha256 = ?", (hand.params_sha256,)
            ).fetchone()[0]
            c.execute(
                "DELETE FROM grasp_sets WHERE part_id = ? AND hand_id = ? AND settings_sha256 = ?",
                (part_id, hand_id, gs.settings_sha256),
            )
            from .planner import PLANNER_VERSION

            cur = c.execute(
                "INSERT INTO grasp_sets (part_id, hand_id, settings_sha256, settings_json, "
                "planner_version, seed, status, message, created_at, n_grasps, n_poses, "
                "planning_time, stats_json) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?) RETURNING id",
                (
                    part_id,
                    hand_id,
                    gs.settings_sha256,
                    json.dumps(gs.settings.to_dict(), sort_keys=True),
                    PLANNER_VERSION,
                    int(gs.settings.seed),
                    gs.status.value,
                    gs.message,
                    float(gs.created_at),
                    n,
                    int(gs.stats.get("poses", 0)),
                    planning_time,
                    json.dumps(
                        {
                            "stats": gs.stats,
                            "timings": gs.timings,
                            "grasps_sha256": _grasps_sha256(
                                poses,
                                contacts,
                                normals,
                                gs.widths,
                                gs.scores,
                                gs.score_terms,
                                gs.facets,
                            ),  # fmt: skip
                        },
                        sort_keys=True,
                    ),
                ),
            )
            set_id = cur.fetchone()[0]
            c.executemany(
                "INSERT INTO grasps VALUES (?,?,?,?,?,?,?,?,?,?,?,?)",
                _grasp_rows(set_id, gs, poses, contacts, normals),
            )
        gs.set_id = set_id
        return set_id

    def load(self, set_id: int):
        """The :class:`GraspSet` stored under ``set_id`` (raises :class:`InputError` if
        there is none)."""
        from .planner import GraspPlannerSettings, GraspSet, GraspStatus

        with self._errors("load a grasp set"):
            c = self._conn
            head = c.execute(
                "SELECT p.name, p.mesh_sha256, p.unit, p.bbox, p.center_mass, p.volume, "
                "h.name, h.params_sha256, s.settings_json, s.status, s.message, "
                "s.created_at, s.stats_json, s.n_grasps FROM grasp_sets s "
                "JOIN parts p ON p.id = s.part_id JOIN hands h ON h.id = s.hand_id "
                "WHERE s.id = ?",
                (int(set_id),),
            ).fetchone()
            if head is None:
                raise InputError(f"{self.path}: no grasp set with id {set_id}")
            rows = c.execute(
                "SELECT pose, contacts, normals, width, score, score_area, score_com, "
                "score_margin, facet_a, facet_b FROM grasps WHERE set_id = ? ORDER BY rank",
                (int(set_id),),
            ).fetchall()
        n = len(rows)
        if n != head[13]:
            raise GraspDBError(
                f"{self.path}: grasp set {set_id} has {n} grasp rows, expected {head[13]}"
            )
        d = _RowDecoder(self.path, int(set_id))
        cols = list(zip(*rows)) if n else [()] * 10
        settings = d.json(head[8], "grasp_sets.settings_json", dict)
        try:
            settings = GraspPlannerSettings.from_dict(settings)
        except (InputError, TypeError, ValueError) as e:
            d.fail("grasp_sets.settings_json", f"holds unusable settings ({e})")
        try:
            status = GraspStatus(head[9])
        except ValueError:
            known = ", ".join(repr(x.value) for x in GraspStatus)
            d.fail("grasp_sets.status", f"is {head[9]!r}, expected one of {known}")
        extra = d.json(head[12], "grasp_sets.stats_json", dict)
        real = d.reals(cols[3:8], ("width", "score", "score_area", "score_com", "score_margin"))
        poses = d.blobs(cols[0], "grasps.pose", 16, finite=True)
        contacts = d.blobs(cols[1], "grasps.contacts", 6)
        normals = d.blobs(cols[2], "grasps.normals", 6)
        facets = d.ints(cols[8:10], ("facet_a", "facet_b")).T.copy()
        stored = extra.get("grasps_sha256")  # absent in sets stored before it was
        if stored is not None and stored != _grasps_sha256(
            poses, contacts, normals, real[0], real[1], real[2:5].T, facets
        ):
            d.fail("grasps", "do not match the set's checksum (the file was changed or damaged)")
        return GraspSet(
            part_name=d.text(head[0], "parts.name"),
            mesh_sha256=d.text(head[1], "parts.mesh_sha256"),
            unit=d.real(head[2], "parts.unit"),
            hand_name=d.text(head[6], "hands.name"),
            hand_sha256=d.text(head[7], "hands.params_sha256"),
            settings=settings,
            status=status,
            message=d.text(head[10], "grasp_sets.message"),
            poses=poses.reshape(n, 4, 4),
            contacts=contacts.reshape(n, 2, 3),
            normals=normals.reshape(n, 2, 3),
            widths=real[0].copy(),
            scores=real[1].copy(),
            score_terms=real[2:5].T.copy(),
            facets=facets,
            part_bounds=d.blob(head[3], "parts.bbox", 6).reshape(2, 3),
            center_mass=d.blob(head[4], "parts.center_mass", 3),
            volume=d.real(head[5], "parts.volume"),
            stats=extra.get("stats", {}),
            timings=extra.get("timings", {}),
            created_at=d.real(head[11], "grasp_sets.created_at"),
            cached=True,
            set_id=int(set_id),
        )

    def find_part(self, name: str) -> tuple[str, float] | None:
        """``(source_path, unit)`` of the newest stored part called ``name``, else None.
        ``source_path`` is '' for parts that were not planned from a file."""
        with self._errors("look up a part"):
            row = self._conn.execute(
                "SELECT source_path, unit FROM parts WHERE name = ? ORDER BY id DESC", (name,)
            ).fetchone()
        return None if row is None else (row[0], row[1])

    def list(self) -> list[GraspSetInfo]:
        """Every stored set (without grasps), oldest first."""
        with self._errors("list grasp sets"):
            rows = self._conn.execute(
                "SELECT s.id, p.name, p.mesh_sha256, h.name, h.params_sha256, "
                "s.settings_sha256, s.status, s.n_grasps, s.created_at, s.planning_time "
                "FROM grasp_sets s JOIN parts p ON p.id = s.part_id "
                "JOIN hands h ON h.id = s.hand_id ORDER BY s.created_at, s.id"
            ).fetchall()
        for r in rows:
            if isinstance(r[0], bool) or not isinstance(r[0], int):  # a corrupt schema's id
                raise GraspDBError(
                    f"{self.path}: a grasp set's id is {r[0]!r}, not an integer: the file is "
                    f"corrupt; move it away, or pass another path or set {ENV_VAR}"
                )
        return [GraspSetInfo(*r) for r in rows]

    def delete(
        self,
        *,
        set_id: int | None = None,
        part: str | None = None,
        mesh_sha256: str | None = None,
    ) -> int:
        """Delete the sets matching every given filter: ``set_id``, ``part`` (name) and/or
        ``mesh_sha256`` (full hex or a prefix of >= 8 characters). Returns how many were
        deleted. Parts and hands left without sets are removed too."""
        where, args = [], []
        if set_id is not None:
            where.append("s.id = ?")
            args.append(int(set_id))
        if part is not None:
            where.append("p.name = ?")
            args.append(part)
        if mesh_sha256 is not None:
            if len(mesh_sha256) < 8:
                raise InputError("mesh_sha256 prefix must have at least 8 hex characters")
            where.append("p.mesh_sha256 LIKE ?")
            args.append(mesh_sha256.lower() + "%")
        if not where:
            raise InputError("delete() needs set_id, part or mesh_sha256")
        self._require_writable("delete grasp sets")
        with self._errors("delete grasp sets"), self._transaction():
            c = self._conn
            ids = [
                r[0]
                for r in c.execute(
                    "SELECT s.id FROM grasp_sets s JOIN parts p ON p.id = s.part_id WHERE "
                    + " AND ".join(where),
                    args,
                )
            ]
            c.executemany("DELETE FROM grasp_sets WHERE id = ?", [(i,) for i in ids])
            c.execute("DELETE FROM parts WHERE id NOT IN (SELECT part_id FROM grasp_sets)")
            c.execute("DELETE FROM hands WHERE id NOT IN (SELECT hand_id FROM grasp_sets)")
        return len(ids)

    def export(self, path: str | PathLike, *, set_ids=None) -> Path:
        """Write the sets ``set_ids`` (default: all) to ``path``: ``.json`` (a list of
        :meth:`GraspSet.to_dict`) or ``.npz`` (arrays keyed ``set<id>/<name>``, plus
        ``set<id>/meta`` holding the JSON metadata). Returns the path."""
        path = Path(path)
        ids = [i.set_id for i in self.list()] if set_ids is None else list(set_ids)
        sets = [self.load(i) for i in ids]
        suffix = path.suffix.lower()
        if suffix not in (".json", ".npz"):
            raise InputError(f"export path must end in .json or .npz, got {path.name!r}")
        path.parent.mkdir(parents=True, exist_ok=True)
        if suffix == ".json":
            doc = {"schema_version": SCHEMA_VERSION, "sets": []}
            for gs in sets:
                doc["sets"].append({"set_id": gs.set_id, **gs.to_dict()})
            path.write_text(json.dumps(doc, indent=1))
        else:
            arrays = {}
            for gs in sets:
                d = gs.to_dict()
                for k in gs.ARRAYS:
                    arrays[f"set{gs.set_id}/{k}"] = getattr(gs, k)
                    d.pop(k)
                arrays[f"set{gs.set_id}/meta"] = np.array(json.dumps(d))
            np.savez(path, **arrays)
        return path


class _RowDecoder:
    """Decodes the stored values of one grasp set, raising :class:`GraspDBError` naming the
    DB file, the set id, the field (``table.column``, plus the grasp rank for per-grasp
    columns) and what was expected. The checks run on whole columns at C speed; the rank
    is searched for only once a column is known to be bad."""

    def __init__(self, path: Path, set_id: int):
        self.path, self.set_id = path, set_id

    def fail(self, field: str, what: str):
        raise GraspDBError(
            f"{self.path}: grasp set {self.set_id}: field {field} {what}; the row is corrupt: "
            "delete the set (dualasm grasps delete --id) to replan it"
        )

    @staticmethod
    def _describe(v) -> str:
        if isinstance(v, bytes):
            return f"a {len(v)}-byte BLOB"
        if isinstance(v, str):
            return f"text {v[:40]!r}"
        return "NULL" if v is None else f"{type(v).__name__} {v!r}"

    def blobs(self, col, field: str, k: int, finite: bool = False) -> np.ndarray:
        """(N, k) float64 from N BLOBs of k little-endian float64 each (all finite, if
        ``finite``)."""
        size = 8 * k
        if not (set(map(type, col)) <= {bytes} and set(map(len, col)) <= {size}):
            for rank, v in enumerate(col):
                if not isinstance(v, bytes) or len(v) != size:
                    self.fail(
                        f"{field} (grasp rank {rank})",
                        f"is {self._describe(v)}, expected a {size}-byte BLOB ({k} float64)",
                    )
        out = np.frombuffer(b"".join(col), dtype=_F8).reshape(len(col), k).copy()
        if finite and not np.isfinite(out).all():
            rank = int(np.flatnonzero(~np.isfinite(out).all(axis=1))[0])
            self.fail(f"{field} (grasp rank {rank})", "holds a value that is not finite")
        return out

    def blob(self, v, field: str, k: int) -> np.ndarray:
        if not isinstance(v, bytes) or len(v) != 8 * k:
            self.fail(field, f"is {self._describe(v)}, expected a {8 * k}-byte BLOB ({k} float64)")
        return np.frombuffer(v, dtype=_F8).copy()

    def reals(self, cols, names) -> np.ndarray:
        """(len(names), N) float64 from REAL (or INTEGER) columns."""
        for name, col in zip(names, cols):
            if not set(map(type, col)) <= {float, int}:
                rank, v = next((r, v) for r, v in enumerate(col) if type(v) not in (float, int))
                self.fail(f"grasps.{name} (grasp rank {rank})",
                          f"is {self._describe(v)}, expected a number")  # fmt: skip
        return np.array(cols, dtype=np.float64).reshape(len(names), -1)

    def ints(self, cols, names) -> np.ndarray:
        for name, col in zip(names, cols):
            if not set(map(type, col)) <= {int}:
                rank, v = next((r, v) for r, v in enumerate(col) if type(v) is not int)
                self.fail(f"grasps.{name} (grasp rank {rank})",
                          f"is {self._describe(v)}, expected an integer")  # fmt: skip
        return np.array(cols, dtype=np.int64).reshape(len(names), -1)

    def real(self, v, field: str) -> float:
        if type(v) not in (float, int):
            self.fail(field, f"is {self._describe(v)}, expected a number")
        return float(v)

    def text(self, v, field: str) -> str:
        if not isinstance(v, str):
            self.fail(field, f"is {self._describe(v)}, expected text")
        return v

    def json(self, v, field: str, kind: type):
        if not isinstance(v, str):
            self.fail(field, f"is {self._describe(v)}, expected JSON text")
        try:
            out = json.loads(v)
        except ValueError as e:
            self.fail(field, f"is not valid JSON ({e}): {v[:60]!r}")
        if kind is dict and not isinstance(out, dict):
            self.fail(field, f"is JSON {type(out).__name__}, expected a JSON object")
        return out


def _grasps_sha256(poses, contacts, normals, widths, scores, terms, facets) -> str:
    """SHA-256 of a set's grasps as stored (float64 and int64, rank order): SQLite keeps no
    checksums, so a damaged page would otherwise load as other grasps, silently."""
    h = hashlib.sha256()
    for a, dtype in ((poses, _F8), (contacts, _F8), (normals, _F8), (widths, _F8),
                     (scores, _F8), (terms, _F8), (facets, "<i8")):  # fmt: skip
        h.update(np.ascontiguousarray(a, dtype=dtype).tobytes())
    return h.hexdigest()


def _grasp_rows(set_id, gs, poses, contacts, normals):
    """Rows for the ``grasps`` table, in rank order (a generator)."""
    terms = gs.score_terms
    for i in range(len(gs)):
        yield (
            set_id,
            i,
            poses[i].tobytes(),
            float(gs.widths[i]),
            contacts[i].tobytes(),
            normals[i].tobytes(),
            float(gs.scores[i]),
            float(terms[i, 0]),
            float(terms[i, 1]),
            float(terms[i, 2]),
            int(gs.facets[i, 0]),
            int(gs.facets[i, 1]),
        )
