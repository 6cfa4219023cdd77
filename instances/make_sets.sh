#!/usr/bin/env bash
# Regenerates every committed instance set from the repository root:
#   bash instances/make_sets.sh            (uses .venv/bin/python, or $PYTHON)
# Same commands, same bytes: the generator is deterministic per (family, n, m, k, seed).
set -euo pipefail
PY=${PYTHON:-.venv/bin/python}
mrta() { "$PY" -m mrta_opt "$@"; }
rm -rf instances/{tiny,small,mid,cvrplib,paper-static,paper-idealized,limited-robots,paper-dynamic,paper-table2,paper-table2-dynamic}

mrta generate --family uniform   --n 6   --m 2  --seeds 0-4 --out instances/tiny
mrta generate --family uniform   --n 8   --m 3  --seeds 0-4 --out instances/tiny

mrta generate --family uniform   --n 12  --m 3  --seeds 0-2 --out instances/small
mrta generate --family clustered --n 15  --m 4  --seeds 0-2 --out instances/small
mrta generate --family uniform   --n 20  --m 5  --seeds 0-3 --out instances/small

mrta generate --family uniform   --n 30  --m 5  --seeds 0-1 --out instances/mid
mrta generate --family uniform   --n 50  --m 10 --seeds 0-1 --out instances/mid
mrta generate --family clustered --n 50  --m 10 --seeds 0-1 --out instances/mid
mrta generate --family uniform   --n 100 --m 20 --seeds 0-1 --out instances/mid

mrta import-vrplib instances/cvrplib/vrplib/*.vrp --out-dir instances/cvrplib

mrta generate --family paper-static    --n 40 --m 8  --seeds 0-9 --out instances/paper-static
mrta generate --family paper-idealized --n 20 --m 5 --k 4 --seeds 0-9 --out instances/paper-idealized
mrta generate --family limited-robots  --n 50 --m 6  --seeds 0-9 --out instances/limited-robots
mrta generate --family paper-dynamic   --n 50 --m 15 --seeds 0-9 --out instances/paper-dynamic
# calibrated to the paper's Table 2 (scripts/calibrate_table2.py; instances/README.md)
mrta generate --family paper-table2         --n 20  --m 12 --seeds 0-9 --out instances/paper-table2
mrta generate --family paper-table2-dynamic --n 100 --m 15 --seeds 0-9 --out instances/paper-table2-dynamic
