#!/usr/bin/env bash
# Re-run the learned policy's rows of the full comparison (reports/full/) after new
# checkpoints: the store's job key is (instance, solver, params, seed, time limit), which
# does not name the checkpoint, so the old three-layer* rows are deleted first. Then the
# paper-static and paper-dynamic reports are rebuilt. About 5 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
DB=${DB:-reports/full/results.sqlite}
MRTA=${MRTA:-.venv/bin/mrta}
PY=${PY:-.venv/bin/python}
$PY scripts/delete_rows.py "$DB" 'three-layer%'
source scripts/learned_jobs.sh
$MRTA report --db $DB --out reports/full/report --title "mrta-opt: all committed sets"
for set in paper-static paper-dynamic; do
  $MRTA report --db $DB --set $set --out reports/full/$set --title "mrta-opt: instances/$set"
done
