"""SQLite results store: one row per job, never two (UNIQUE job key), written one transaction
per row by the runner's parent process only.

A rollback journal (``journal_mode=DELETE``, ``synchronous=FULL``): every committed row is in
the ``.sqlite`` file itself as soon as its transaction ends, so a store copied or committed
after the writer was killed (SIGKILL) holds every finished row, and an interrupted transaction
leaves nothing behind, which is what makes a killed ``mrta bench`` resumable. (In WAL mode the
rows of a killed writer lived only in ``-wal``, which a plain copy leaves behind.) Static runs
and dynamic episodes share the ``runs`` table (``kind`` = 'static' | 'dynamic'; episode
metrics go in ``metrics`` JSON).

Every open runs ``PRAGMA quick_check`` and requires this schema's ``meta.schema_version``
(a new, empty file gets it): a corrupt file, another tool's database or a store of another
schema version is refused with one line rather than written to. ``readonly=True`` (reports)
opens the file with SQLite's ``mode=ro``: nothing is created, converted or added.

Schema 2 added the provenance columns (``code_commit``, ``code_dirty``, ``code_tree``,
``code_version``, ``checkpoint_sha256``, ``provenance``; :mod:`mrta_opt.bench.provenance`). A
schema-1 store is migrated when opened for writing (its rows keep NULL there: provenance
unknown) and read as it is when opened read-only.
"""

from __future__ import annotations

import json
import os
import socket
import sqlite3
import time
import urllib.parse
from datetime import datetime, UTC
from pathlib import Path
from typing import Any, Iterable, Mapping

from mrta_opt.bench.record import RunRecord
from mrta_opt.bench.jobs import InstanceRef
from mrta_opt.budget import LEASE
from mrta_opt.errors import InputError
from mrta_opt.instance import Instance

SCHEMA_VERSION = 2
#: Older schema versions this one reads (read-only as they are; migrated when opened to write).
MIGRATABLE = ("1",)
#: Columns schema 2 added to ``runs`` (NULL in rows of a migrated schema-1 store).
PROVENANCE_COLUMNS = (
    ("code_commit", "TEXT"),
    ("code_dirty", "INTEGER"),
    ("code_tree", "TEXT"),
    ("code_version", "TEXT"),
    ("checkpoint_sha256", "TEXT"),
    ("provenance", "TEXT"),
)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS instances (
    sha256 TEXT PRIMARY KEY, name TEXT NOT NULL, set_name TEXT NOT NULL, path TEXT NOT NULL,
    n INTEGER NOT NULL, m INTEGER NOT NULL, k INTEGER NOT NULL, body TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY,
    kind TEXT NOT NULL DEFAULT 'static' CHECK (kind IN ('static', 'dynamic')),
    instance_sha256 TEXT NOT NULL REFERENCES instances(sha256),
    instance_name TEXT NOT NULL, instance_set TEXT NOT NULL,
    n INTEGER NOT NULL, m INTEGER NOT NULL, k INTEGER NOT NULL,
    solver TEXT NOT NULL, params TEXT NOT NULL, seed INTEGER NOT NULL, time_limit REAL NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('ok', 'refused', 'error')),
    objective REAL, reward REAL, activation_cost REAL, distance_cost REAL,
    feasible INTEGER, optimal INTEGER, bound REAL, runtime REAL,
    trace TEXT, routes TEXT, metrics TEXT, versions TEXT,
    error TEXT, integrity TEXT, host TEXT, created_at TEXT NOT NULL,
    code_commit TEXT, code_dirty INTEGER, code_tree TEXT, code_version TEXT, checkpoint_sha256 TEXT,
    provenance TEXT,
    UNIQUE (kind, instance_sha256, solver, params, seed, time_limit)
);
CREATE TABLE IF NOT EXISTS bounds (
    instance_sha256 TEXT PRIMARY KEY, value REAL, method TEXT, runtime REAL, error TEXT,
    created_at TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS sweeps (
    id INTEGER PRIMARY KEY, started_at TEXT NOT NULL, finished_at TEXT, conditions TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS claims (
    kind TEXT NOT NULL, instance_sha256 TEXT NOT NULL, solver TEXT NOT NULL, params TEXT NOT NULL,
    seed INTEGER NOT NULL, time_limit REAL NOT NULL, owner TEXT NOT NULL, claimed_at REAL NOT NULL,
    PRIMARY KEY (kind, instance_sha256, solver, params, seed, time_limit)
);
"""

#: Columns of ``runs`` a caller may set (id and created_at are the store's).
RUN_COLUMNS = (
    "kind",
    "instance_sha256",
    "instance_name",
    "instance_set",
    "n",
    "m",
    "k",
    "solver",
    "params",
    "seed",
    "time_limit",
    "status",
    "objective",
    "reward",
    "activation_cost",
    "distance_cost",
    "feasible",
    "optimal",
    "bound",
    "runtime",
    "trace",
    "routes",
    "metrics",
    "versions",
    "error",
    "integrity",
    "host",
    "code_commit",
    "code_dirty",
    "code_tree",
    "code_version",
    "checkpoint_sha256",
    "provenance",
)
_JSON_COLUMNS = ("params", "trace", "routes", "metrics", "versions", "provenance")


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="microseconds")


def claim_lease(time_limit: float) -> float:
    """Seconds a claim on a job of ``time_limit`` holds (:data:`mrta_opt.budget.LEASE`): past
    the executors' hard limit, so a live run's claim never lapses while its job may still run."""
    return LEASE.allowed(float(time_limit))


def _started_at(pid: int) -> float | None:
    """When process ``pid`` started (Unix time), from /proc; None where that cannot be read."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as f:
            ticks = int(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/stat", encoding="ascii") as f:
            boot = next(int(line.split()[1]) for line in f if line.startswith("btime "))
        return boot + ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, StopIteration):
        return None


def _alive(owner: str, claimed_at: float | None = None) -> bool:
    """Whether the ``host:pid`` owning a claim (made at ``claimed_at``) may still run: a process
    on another host is taken to (its claim lapses with its lease); on this host, whether the
    pid exists and is the process that claimed (not a later one given the same pid)."""
    host, _, pid = owner.rpartition(":")
    if host != socket.gethostname() or not pid.isdigit():
        return True
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    started = _started_at(int(pid))
    if claimed_at is not None and started is not None and started > claimed_at + 2.0:
        return False  # the pid was reused: the claimant is gone
    return True


class Store:
    """The results database at ``path`` (created on first use unless ``readonly``)."""

    def __init__(self, path: str | Path, *, readonly: bool = False):
        self.path = Path(path)
        self.readonly = readonly
        #: Bounds computed while reading a read-only store (see :meth:`put_bound`).
        self.pending_bounds: dict[str, tuple] = {}
        if self.path.is_dir():
            raise InputError("--db", f"{self.path}: is a directory, expected a results store file")
        if readonly and not self.path.is_file():
            raise InputError("--db", f"{self.path}: no such results store")
        try:  # a wrong --db (not SQLite, unwritable) is an argument error, not a crash
            if readonly:
                uri = f"file:{urllib.parse.quote(str(self.path.resolve()))}?mode=ro"
                self.conn = sqlite3.connect(uri, uri=True, isolation_level=None, timeout=30.0)
            else:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                # isolation_level=None: we issue BEGIN/COMMIT ourselves, one transaction per row.
                self.conn = sqlite3.connect(str(self.path), isolation_level=None, timeout=30.0)
        except (OSError, sqlite3.Error) as exc:
            raise InputError("--db", f"{self.path}: cannot open ({exc})") from None
        try:
            self.conn.row_factory = sqlite3.Row
            self._check_intact()
            tables = self._tables()
            #: the schema version of the file as opened (an older one is read as it is)
            self.schema_version = str(SCHEMA_VERSION)
            if readonly or tables:  # an existing database must be a store of this schema
                self.schema_version = self._check_schema(tables)
            if not readonly:
                try:  # a store made in WAL mode (before) moves to the rollback journal
                    self.conn.execute("PRAGMA journal_mode=DELETE")
                except sqlite3.OperationalError:  # another connection holds it in WAL: stays WAL
                    pass
                self.conn.execute("PRAGMA synchronous=FULL")
                self.conn.execute("PRAGMA foreign_keys=ON")
                if self.schema_version != str(SCHEMA_VERSION):
                    self._migrate()
                self.conn.executescript(_SCHEMA)
                self.conn.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
        except InputError:
            self.conn.close()
            raise
        except sqlite3.OperationalError as exc:
            self.conn.close()
            if readonly or "locked" not in str(exc):  # locked: a real failure, not bad input
                raise InputError("--db", f"{self.path}: cannot read ({exc})") from None
            raise
        except sqlite3.DatabaseError as exc:
            self.conn.close()
            raise InputError("--db", f"{self.path}: not a results store ({exc})") from None

    def _check_intact(self) -> None:
        """``PRAGMA quick_check``: a store damaged in the middle is refused, not written to."""
        try:
            problems = [r[0] for r in self.conn.execute("PRAGMA quick_check(3)")]
        except sqlite3.DatabaseError as exc:
            if not getattr(exc, "sqlite_errorname", "").startswith("SQLITE_CORRUPT"):
                raise  # not a database at all, locked, I/O: handled by the caller
            problems = [str(exc)]
        if problems != ["ok"]:
            raise InputError(
                "--db",
                f"{self.path}: corrupt results store (quick_check: "
                f"{'; '.join(problems)[:200]}); restore it from a copy",
            )

    def _tables(self) -> set[str]:
        return {r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}

    def _migrate(self) -> None:
        """Schema 1 -> 2 in one transaction: the provenance columns, NULL (unknown) in old rows."""
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            have = {r[1] for r in self.conn.execute("PRAGMA table_info(runs)")}
            for name, kind in PROVENANCE_COLUMNS:
                if name not in have:
                    self.conn.execute(f"ALTER TABLE runs ADD COLUMN {name} {kind}")
            self.conn.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),))
            self.conn.execute(
                "INSERT OR REPLACE INTO meta VALUES ('migrated_from', ?)",
                (f"schema_version {self.schema_version} at {_now()}",),
            )
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        self.schema_version = str(SCHEMA_VERSION)

    def _check_schema(self, tables: set[str]) -> str:
        version = None
        if "meta" in tables:
            try:
                row = self.conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
            except sqlite3.OperationalError:  # another tool's table called meta
                row = None
            version = None if row is None else str(row[0])
        if version is None:
            raise InputError("--db", f"{self.path}: not an mrta-opt results store (no schema_version in a meta table)")
        if version != str(SCHEMA_VERSION) and version not in MIGRATABLE:
            raise InputError(
                "--db",
                f"{self.path}: results store schema_version {version!r}; this "
                f"mrta-opt reads schema_version {SCHEMA_VERSION!r}"[:300],
            )
        missing = {"instances", "runs", "bounds"} - tables
        if missing:
            raise InputError(
                "--db", f"{self.path}: not an mrta-opt results store (no table {', '.join(sorted(missing))})"
            )
        return str(version)

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # ------------------------------------------------------------ writing
    def add_instance(self, ref: InstanceRef) -> None:
        self.conn.execute(
            "INSERT OR IGNORE INTO instances VALUES (?,?,?,?,?,?,?,?)",
            (ref.sha256, ref.name, ref.set_name, ref.path, ref.n, ref.m, ref.k, ref.text),
        )

    def insert_run(self, row: Mapping[str, Any]) -> bool:
        """Store one job's row in its own transaction; False if its key is already stored."""
        unknown = set(row) - set(RUN_COLUMNS)
        if unknown:
            raise KeyError(f"unknown run columns: {sorted(unknown)}")
        cols = [c for c in RUN_COLUMNS if c in row]
        vals = [
            json.dumps(row[c], allow_nan=False)
            if c in _JSON_COLUMNS and not isinstance(row[c], str) and row[c] is not None
            else row[c]
            for c in cols
        ]
        sql = (
            f"INSERT INTO runs ({', '.join(cols)}, created_at) VALUES ({', '.join('?' * len(cols))}, ?) "
            "ON CONFLICT DO NOTHING"
        )
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            cur = self.conn.execute(sql, (*vals, _now()))
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        return cur.rowcount == 1

    def delete_errors(self, keys: Iterable[tuple]) -> int:
        """Drop the error rows of these job keys (this run's jobs), so the run retries them;
        failures recorded by other runs (other solvers, seeds, sets) stay."""
        sql = (
            "DELETE FROM runs WHERE status = 'error' AND kind = ? AND instance_sha256 = ? "
            "AND solver = ? AND params = ? AND seed = ? AND time_limit = ?"
        )
        deleted = 0
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            for key in set(keys):
                deleted += self.conn.execute(sql, tuple(key)).rowcount
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        return deleted

    # Two benches on one store: each job being run is claimed (host:pid), and the other run
    # skips it while that process lives and the claim is younger than its lease.
    _KEY_WHERE = "kind = ? AND instance_sha256 = ? AND solver = ? AND params = ? AND seed = ? AND time_limit = ?"

    @property
    def owner(self) -> str:
        return f"{socket.gethostname()}:{os.getpid()}"

    def claim(self, key: tuple, lease_s: float) -> bool:
        """Claim job ``key`` for this process; False while another live run holds a claim on
        it younger than ``lease_s`` seconds (a killed run's claims lapse at once on this host)."""
        now = time.time()
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            row = self.conn.execute(
                f"SELECT owner, claimed_at FROM claims WHERE {self._KEY_WHERE}", tuple(key)
            ).fetchone()
            if row is not None and row[0] != self.owner and now - row[1] < lease_s and _alive(row[0], row[1]):
                self.conn.execute("ROLLBACK")
                return False
            self.conn.execute("INSERT OR REPLACE INTO claims VALUES (?,?,?,?,?,?,?,?)", (*key, self.owner, now))
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        return True

    def purge_stale_claims(self) -> list[str]:
        """Drop the claims no live run holds: a dead (or reused) pid on this host, or older than
        the job's worst case (:func:`claim_lease`) wherever it ran; their owners, one per claim.
        A killed ``mrta bench`` leaves its claims behind; the next run clears them first."""
        now = time.time()
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            rows = self.conn.execute("SELECT rowid, owner, claimed_at, time_limit FROM claims").fetchall()
            stale = [
                (rid, owner)
                for rid, owner, at, tl in rows
                if owner != self.owner and (now - at >= claim_lease(tl) or not _alive(owner, at))
            ]
            for rid, _ in stale:
                self.conn.execute("DELETE FROM claims WHERE rowid = ?", (rid,))
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        return [owner for _, owner in stale]

    def claims(self) -> list[dict[str, Any]]:
        return [dict(r) for r in self.conn.execute("SELECT * FROM claims ORDER BY claimed_at")]

    def release_claims(self) -> None:
        """Drop this process's claims (at the end of a run)."""
        self.conn.execute("DELETE FROM claims WHERE owner = ?", (self.owner,))

    def put_bound(
        self, sha256: str, value: float | None, method: str, runtime: float, error: str | None = None
    ) -> None:
        """Cache a relaxation bound; a read-only store keeps it in ``pending_bounds``."""
        row = (sha256, value, method, runtime, error, _now())
        if self.readonly:
            self.pending_bounds[sha256] = row
            return
        self.conn.execute("INSERT OR REPLACE INTO bounds VALUES (?,?,?,?,?,?)", row)

    # ------------------------------------------------------------ reading
    def existing_keys(self) -> set[tuple]:
        cur = self.conn.execute("SELECT kind, instance_sha256, solver, params, seed, time_limit FROM runs")
        return {tuple(r) for r in cur}

    def count(self, where: str = "1", args: Iterable[Any] = ()) -> int:
        return self.conn.execute(f"SELECT COUNT(*) FROM runs WHERE {where}", tuple(args)).fetchone()[0]

    def runs(self, kind: str | None = None) -> list[RunRecord]:
        """Every stored row (JSON columns decoded) as a frozen record, oldest first."""
        sql = "SELECT * FROM runs" + (" WHERE kind = ?" if kind else "") + " ORDER BY id"
        out = []
        for r in self.conn.execute(sql, (kind,) if kind else ()):
            d = {c: None for c, _ in PROVENANCE_COLUMNS} | dict(r)  # a schema-1 store read as it is
            for c in _JSON_COLUMNS:
                if d[c] is not None:
                    d[c] = json.loads(d[c])
            for c in ("feasible", "optimal", "code_dirty"):
                if d[c] is not None:
                    d[c] = bool(d[c])
            out.append(RunRecord.of(d))
        return out

    def begin_sweep(self, conditions: Mapping[str, Any]) -> int:
        """Record the conditions of a sweep about to store runs (mrta_opt.bench.conditions);
        its runs are the rows created until :meth:`end_sweep`."""
        cur = self.conn.execute(
            "INSERT INTO sweeps (started_at, conditions) VALUES (?, ?)",
            (_now(), json.dumps(conditions, allow_nan=False, default=str)),
        )
        return int(cur.lastrowid)

    def end_sweep(self, sweep_id: int) -> None:
        self.conn.execute("UPDATE sweeps SET finished_at = ? WHERE id = ?", (_now(), sweep_id))

    def sweeps(self) -> list[dict[str, Any]]:
        """Every recorded sweep, oldest first (``conditions`` decoded); none in a store
        written before sweeps were recorded."""
        if "sweeps" not in self._tables():  # an older store opened read-only
            return []
        cur = self.conn.execute("SELECT * FROM sweeps ORDER BY id")
        return [{**dict(r), "conditions": json.loads(r["conditions"])} for r in cur]

    def instance_rows(self) -> dict[str, dict[str, Any]]:
        cur = self.conn.execute("SELECT sha256, name, set_name, path, n, m, k FROM instances")
        return {r["sha256"]: dict(r) for r in cur}

    def instance(self, sha256: str) -> Instance:
        row = self.conn.execute("SELECT body FROM instances WHERE sha256 = ?", (sha256,)).fetchone()
        if row is None:
            raise KeyError(sha256)
        return Instance.from_dict(json.loads(row[0]))

    def bound(self, sha256: str) -> dict[str, Any] | None:
        if sha256 in self.pending_bounds:
            cols = ("instance_sha256", "value", "method", "runtime", "error", "created_at")
            return dict(zip(cols, self.pending_bounds[sha256]))
        row = self.conn.execute("SELECT * FROM bounds WHERE instance_sha256 = ?", (sha256,)).fetchone()
        return dict(row) if row else None

    def stored_provenance(self) -> dict[tuple, tuple[str | None, str | None, bool | None, str | None]]:
        """job key -> (code_tree, code_commit, code_dirty, checkpoint_sha256) of its stored row."""
        cur = self.conn.execute(
            "SELECT kind, instance_sha256, solver, params, seed, time_limit, code_tree, "
            "code_commit, code_dirty, checkpoint_sha256 FROM runs"
        )
        return {tuple(r[:6]): (r[6], r[7], None if r[8] is None else bool(r[8]), r[9]) for r in cur}

    def delete_runs(self, keys: Iterable[tuple]) -> int:
        """Drop the rows of these job keys (stale rows about to be rerun), one transaction."""
        deleted = 0
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            for key in set(keys):
                deleted += self.conn.execute(f"DELETE FROM runs WHERE {self._KEY_WHERE}", tuple(key)).rowcount
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        return deleted

    def has_run(self, key: tuple) -> bool:
        """Whether a row with this job key is stored (by this or any other run)."""
        return (
            self.conn.execute(
                "SELECT 1 FROM runs WHERE kind = ? AND instance_sha256 = ? AND solver = ? AND params = ? "
                "AND seed = ? AND time_limit = ? LIMIT 1",
                tuple(key),
            ).fetchone()
            is not None
        )
