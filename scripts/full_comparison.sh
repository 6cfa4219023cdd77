#!/usr/bin/env bash
# The full comparison behind reports/full/: every solver on the committed static sets.
# Resumable (the store skips finished jobs); the reports alone are the last loop below.
set -euo pipefail
cd "$(dirname "$0")/.."
DB=${DB:-reports/full/results.sqlite}
MRTA=${MRTA:-.venv/bin/mrta}
CV="instances/cvrplib/A-n32-k5.json instances/cvrplib/P-n50-k7.json instances/cvrplib/E-n51-k5.json instances/cvrplib/A-n80-k10.json"
# mid-size sets and the four larger CVRPLIB instances: heuristics at 1 / 5 / 30 s
for tl in 1 5 30; do
  $MRTA bench --quiet --instances instances/mid $CV --solvers pyvrp,ga,pso,auction,cbba,greedy --n-seeds 3 --time-limit $tl --db $DB
  # OR-Tools routing takes no seed: one run per instance and limit
  $MRTA bench --quiet --instances instances/mid $CV --solvers ortools --n-seeds 1 --time-limit $tl --db $DB
done
# tiny + small + the small CVRPLIB instances: every solver, exact ones with room to prove
SMALLCV=$(ls instances/cvrplib/*.json | grep -v -e A-n32 -e P-n50 -e E-n51 -e A-n80 -e best_known -e manifest)
$MRTA bench --quiet --instances instances/tiny instances/small --solvers all --n-seeds 1 --time-limit 10 --db $DB
$MRTA bench --quiet --instances instances/paper-static --solvers milp,cpsat,pyvrp,ortools,ga,pso,auction,cbba,greedy --n-seeds 1 --time-limit 10 --db $DB
$MRTA bench --quiet --instances $SMALLCV --solvers milp,cpsat,pyvrp,ortools,ga,pso,auction,cbba,greedy --n-seeds 1 --time-limit 20 --db $DB
# exact solvers on mid + CVRPLIB for proven bounds (they refuse what is too large)
$MRTA bench --quiet --instances instances/mid $CV --solvers milp,cpsat --n-seeds 1 --time-limit 20 --db $DB
$MRTA bench --quiet --instances instances/paper-static --solvers bnp --n-seeds 1 --time-limit 10 --db $DB
source scripts/learned_jobs.sh  # the learned policy (also rerun alone by learned_rows.sh)
$MRTA bench --quiet --instances instances/paper-dynamic --policies auction,rolling:greedy,rolling:pyvrp,rolling:ortools,rolling:ga --n-seeds 1 --time-limit 1 --db $DB
# one report over everything, and one per instance set (a ranking is only fair within a set)
$MRTA report --db $DB --out reports/full/report --title "mrta-opt: all committed sets"
for set in tiny small mid cvrplib paper-static paper-dynamic; do
  $MRTA report --db $DB --set $set --out reports/full/$set --title "mrta-opt: instances/$set"
done
