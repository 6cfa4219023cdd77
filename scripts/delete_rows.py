"""Delete a solver family's stored rows before rerunning them after a new checkpoint (the store's
job key does not name the checkpoint).

    .venv/bin/python scripts/delete_rows.py DB 'nco%'        # SQL LIKE pattern on the solver name
"""

from __future__ import annotations

import sqlite3
import sys


def main() -> None:
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    db, pattern = sys.argv[1], sys.argv[2]
    con = sqlite3.connect(db)
    with con:
        n = con.execute("DELETE FROM runs WHERE solver LIKE ?", (pattern,)).rowcount
    print(f"deleted {n} old {pattern.rstrip('%')} rows")


if __name__ == "__main__":
    main()
