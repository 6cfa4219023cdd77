"""SQLite results store: one row per job, never two (UNIQUE job key), written one transaction
per row by the runner's parent process only.

WAL mode with ``synchronous=NORMAL``: a committed row survives the writer being killed
(SIGKILL), and an interrupted transaction leaves nothing behind, which is what makes a killed
``mrta bench`` resumable. Static runs and dynamic episodes share the ``runs`` table
(``kind`` = 'static' | 'dynamic'; episode metrics go in ``metrics`` JSON).
"""

from __future__ import annotations

import json
import sqlite3
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable, Mapping

from mrta_opt.bench.jobs import InstanceRef
from mrta_opt.errors import InputError
from mrta_opt.instance import Instance

SCHEMA_VERSION = 1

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
    UNIQUE (kind, instance_sha256, solver, params, seed, time_limit)
);
CREATE TABLE IF NOT EXISTS bounds (
    instance_sha256 TEXT PRIMARY KEY, value REAL, method TEXT, runtime REAL, error TEXT,
    created_at TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS sweeps (
    id INTEGER PRIMARY KEY, started_at TEXT NOT NULL, finished_at TEXT, conditions TEXT NOT NULL
);
"""

#: Columns of ``runs`` a caller may set (id and created_at are the store's).
RUN_COLUMNS = ("kind", "instance_sha256", "instance_name", "instance_set", "n", "m", "k", "solver",
               "params", "seed", "time_limit", "status", "objective", "reward", "activation_cost",
               "distance_cost", "feasible", "optimal", "bound", "runtime", "trace", "routes",
               "metrics", "versions", "error", "integrity", "host")
_JSON_COLUMNS = ("params", "trace", "routes", "metrics", "versions")


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="microseconds")


class Store:
    """The results database at ``path`` (created on first use)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if self.path.is_dir():
            raise InputError("--db", f"{self.path}: is a directory, expected a results store file")
        try:  # a wrong --db (not SQLite, unwritable) is an argument error, not a crash
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # isolation_level=None: we issue BEGIN/COMMIT ourselves, one transaction per row.
            self.conn = sqlite3.connect(str(self.path), isolation_level=None, timeout=30.0)
        except (OSError, sqlite3.Error) as exc:
            raise InputError("--db", f"{self.path}: cannot open ({exc})") from None
        try:
            self.conn.row_factory = sqlite3.Row
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA synchronous=NORMAL")
            self.conn.execute("PRAGMA foreign_keys=ON")
            self.conn.executescript(_SCHEMA)
            self.conn.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
        except sqlite3.OperationalError:  # e.g. locked: a real failure, not bad input
            self.conn.close()
            raise
        except sqlite3.DatabaseError as exc:
            self.conn.close()
            raise InputError("--db", f"{self.path}: not a results store ({exc})") from None

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # ------------------------------------------------------------ writing
    def add_instance(self, ref: InstanceRef) -> None:
        self.conn.execute("INSERT OR IGNORE INTO instances VALUES (?,?,?,?,?,?,?,?)",
                          (ref.sha256, ref.name, ref.set_name, ref.path, ref.n, ref.m, ref.k, ref.text))

    def insert_run(self, row: Mapping[str, Any]) -> bool:
        """Store one job's row in its own transaction; False if its key is already stored."""
        unknown = set(row) - set(RUN_COLUMNS)
        if unknown:
            raise KeyError(f"unknown run columns: {sorted(unknown)}")
        cols = [c for c in RUN_COLUMNS if c in row]
        vals = [json.dumps(row[c], allow_nan=False) if c in _JSON_COLUMNS and not isinstance(row[c], str)
                and row[c] is not None else row[c] for c in cols]
        sql = (f"INSERT INTO runs ({', '.join(cols)}, created_at) VALUES ({', '.join('?' * len(cols))}, ?) "
               "ON CONFLICT DO NOTHING")
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            cur = self.conn.execute(sql, (*vals, _now()))
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        return cur.rowcount == 1

    def delete_errors(self) -> int:
        """Drop rows whose solver raised, so the next run retries them."""
        cur = self.conn.execute("DELETE FROM runs WHERE status = 'error'")
        return cur.rowcount

    def begin_sweep(self, conditions: Mapping[str, Any]) -> int:
        """Record the conditions of a sweep about to store runs (mrta_opt.bench.conditions);
        its runs are the rows created until :meth:`end_sweep`."""
        cur = self.conn.execute("INSERT INTO sweeps (started_at, conditions) VALUES (?, ?)",
                                (_now(), json.dumps(conditions, allow_nan=False, default=str)))
        return int(cur.lastrowid)

    def end_sweep(self, sweep_id: int) -> None:
        self.conn.execute("UPDATE sweeps SET finished_at = ? WHERE id = ?", (_now(), sweep_id))

    def put_bound(self, sha256: str, value: float | None, method: str, runtime: float,
                  error: str | None = None) -> None:
        self.conn.execute("INSERT OR REPLACE INTO bounds VALUES (?,?,?,?,?,?)",
                          (sha256, value, method, runtime, error, _now()))

    # ------------------------------------------------------------ reading
    def existing_keys(self) -> set[tuple]:
        cur = self.conn.execute("SELECT kind, instance_sha256, solver, params, seed, time_limit FROM runs")
        return {tuple(r) for r in cur}

    def count(self, where: str = "1", args: Iterable[Any] = ()) -> int:
        return self.conn.execute(f"SELECT COUNT(*) FROM runs WHERE {where}", tuple(args)).fetchone()[0]

    def runs(self, kind: str | None = None) -> list[dict[str, Any]]:
        """Every stored row (JSON columns decoded), oldest first."""
        sql = "SELECT * FROM runs" + (" WHERE kind = ?" if kind else "") + " ORDER BY id"
        out = []
        for r in self.conn.execute(sql, (kind,) if kind else ()):
            d = dict(r)
            for c in _JSON_COLUMNS:
                if d[c] is not None:
                    d[c] = json.loads(d[c])
            for c in ("feasible", "optimal"):
                if d[c] is not None:
                    d[c] = bool(d[c])
            out.append(d)
        return out

    def sweeps(self) -> list[dict[str, Any]]:
        """Every recorded sweep, oldest first (``conditions`` decoded)."""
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
        row = self.conn.execute("SELECT * FROM bounds WHERE instance_sha256 = ?", (sha256,)).fetchone()
        return dict(row) if row else None
