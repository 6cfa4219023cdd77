"""Table 2's results store: the gzipped copy that travels in git, stale learned runs, the bounds
borrowed from reports/full."""

from __future__ import annotations

import gzip
from pathlib import Path
from typing import Iterable

from mrta_opt.io import write_atomic
from paper.table2.spec import Method, canon


def drop_stale(store, methods: Iterable[Method], kind: str, root: Path) -> int:
    """Delete stored runs of learned methods made before their checkpoint file was last
    written (a retrained checkpoint at the same path is a new policy: rerun it); a relative
    checkpoint is relative to ``root``."""
    from datetime import datetime, UTC

    n = 0
    for m in methods:
        p = Path(m.params["checkpoint"])
        p = p if p.is_absolute() else root / p
        if not p.is_file():
            continue
        written = datetime.fromtimestamp(p.stat().st_mtime, UTC).isoformat(timespec="microseconds")
        cur = store.conn.execute(
            "DELETE FROM runs WHERE kind = ? AND solver = ? AND params = ? AND created_at < ?",
            (kind, m.solver, canon(m.params), written),
        )
        n += cur.rowcount
    return n


def unpack_store(db: Path) -> bool:
    """The store travels in git as ``table2.sqlite.gz`` (its dynamic rows hold every episode's
    events: 9 MB raw, 1.3 MB gzipped; the raw file is ignored): restore it when only the
    archive is here, so a rebuild keeps the stored runs. Returns whether it did."""
    gz = db.with_name(db.name + ".gz")
    if db.exists() or not gz.is_file():
        return False
    with gzip.open(gz, "rb") as fh:
        write_atomic(db, fh.read())
    return True


def pack_store(db: Path) -> None:
    """Write ``table2.sqlite.gz`` beside the store (atomically; mtime 0, so the same store
    gives the same bytes)."""
    if db.is_file():
        write_atomic(db.with_name(db.name + ".gz"), gzip.compress(db.read_bytes(), 9, mtime=0))


def copy_bounds(full_db: Path, store, shas: set[str]) -> None:
    """The reused sets' cached bounds (relaxation, column generation, time-aware) into this store, so its
    references do not recompute them."""
    from mrta_opt.bench.gaps import COLGEN_KEY, COLGEN_TIMED_KEY
    from mrta_opt.bench.store import Store

    with Store(full_db, readonly=True) as full:
        for sha in shas:
            for key in (sha, sha + COLGEN_KEY, sha + COLGEN_TIMED_KEY):
                row = full.bound(key)
                if row is not None and store.bound(key) is None:
                    store.put_bound(key, row["value"], row["method"], row["runtime"], row["error"])
