#!/usr/bin/env bash
# The learned policy's jobs of the full comparison (sourced by full_comparison.sh and
# learned_rows.sh, which set DB and MRTA): the static variants on paper-static, the dynamic
# policies on paper-dynamic.
$MRTA bench --quiet --instances instances/paper-static --solvers three-layer,three-layer+ls,three-layer-distance --n-seeds 1 --time-limit 10 --db $DB
$MRTA bench --quiet --instances instances/paper-static --solvers three-layer --params '{"three-layer": {"sequencer": "insertion"}}' --n-seeds 1 --time-limit 10 --db $DB
$MRTA bench --quiet --instances instances/paper-static --solvers three-layer,three-layer-distance --params '{"three-layer": {"mode": "sample", "n_samples": 16}, "three-layer-distance": {"mode": "sample", "n_samples": 16}}' --n-seeds 1 --time-limit 10 --db $DB
$MRTA bench --quiet --instances instances/paper-dynamic --policies three-layer,three-layer-distance --n-seeds 1 --time-limit 1 --db $DB
# nco (learned/nco): greedy, x8 augmentation, x8 + 8 starts, and with the local-search polish, on every static set
NCO_SETS="instances/tiny instances/small instances/mid instances/cvrplib instances/paper-static"
$MRTA bench --quiet --instances $NCO_SETS --solvers nco,nco+ls --n-seeds 1 --time-limit 10 --db $DB
$MRTA bench --quiet --instances $NCO_SETS --solvers nco --params '{"nco": {"augment": 8}}' --n-seeds 1 --time-limit 10 --db $DB
$MRTA bench --quiet --instances $NCO_SETS --solvers nco --params '{"nco": {"augment": 8, "starts": 8}}' --n-seeds 1 --time-limit 10 --db $DB
$MRTA bench --quiet --instances instances/paper-dynamic --policies nco --n-seeds 1 --time-limit 1 --db $DB
