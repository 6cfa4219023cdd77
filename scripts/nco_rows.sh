#!/usr/bin/env bash
# Re-run nco's rows of the full comparison (reports/full/) after a new nco checkpoint: the
# store's job key does not name the checkpoint, so the old nco* rows are deleted first; then
# nco's jobs of learned_jobs.sh, and the equal-wall-time rows (PyVRP and nco+ls at 0.02, 0.05 and
# 0.1 s on paper-static and mid, for the reports' Pareto fronts); then the reports are rebuilt.
set -euo pipefail
cd "$(dirname "$0")/.."
DB=${DB:-reports/full/results.sqlite}
MRTA=${MRTA:-.venv/bin/mrta}
PY=${PY:-.venv/bin/python}
$PY scripts/delete_rows.py "$DB" 'nco%'
grep -iE 'nco' scripts/learned_jobs.sh | grep -v '^#' > /tmp/nco_jobs.$$
source /tmp/nco_jobs.$$ && rm -f /tmp/nco_jobs.$$
for tl in 0.02 0.05 0.1; do
  $MRTA bench --quiet --instances instances/paper-static instances/mid --solvers pyvrp --n-seeds 1 --time-limit $tl --db $DB
  $MRTA bench --quiet --instances instances/paper-static instances/mid --solvers nco+ls --n-seeds 1 --time-limit $tl --db $DB
done
$MRTA report --db $DB --out reports/full/report --title "mrta-opt: all committed sets"
for set in tiny small mid cvrplib paper-static paper-dynamic; do
  $MRTA report --db $DB --set $set --out reports/full/$set --title "mrta-opt: instances/$set"
done
$PY scripts/learned_table.py
