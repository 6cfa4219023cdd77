#!/usr/bin/env bash
# Held-out figures of the learned policy behind reports/learned/: every committed checkpoint on
# seeds 0-9 of its family (static: greedy and best-of-16; dynamic: greedy simulator episodes),
# and the Sequence layer against Held-Karp. One thread each; about 6 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=reports/learned
for ck in paper-static paper-static-spatial paper-static-distance; do
  $PY -m learned.three_layer.evaluate learned/checkpoints/$ck.pt --seeds 0-9 -o $OUT/$ck-eval.json > /dev/null
done
$PY -m learned.three_layer.evaluate learned/checkpoints/paper-static.pt --seeds 0-9 --sequencer insertion \
    -o $OUT/paper-static-insertion-eval.json > /dev/null
for ck in paper-dynamic paper-dynamic-distance; do
  $PY -m learned.three_layer.evaluate learned/checkpoints/$ck.pt --family paper-dynamic --dynamic --seeds 0-9 \
      -o $OUT/$ck-eval.json > /dev/null
done
$PY -m learned.three_layer.sequence.evaluate --checkpoint learned/checkpoints/sequence.pt --sizes 5,10,15,20 \
    --instances 200 --out $OUT/sequence_eval_table.md
$PY - <<'PY'
import json
for name in ("paper-static", "paper-static-insertion", "paper-static-spatial", "paper-static-distance",
             "paper-dynamic", "paper-dynamic-distance"):
    d = json.load(open(f"reports/learned/{name}-eval.json"))
    for mode in ("greedy", "sample"):
        if mode in d:
            r = d[mode]
            print(f"{name:24s} {mode:6s} objective {r['objective_mean']:7.1f} ± {r['objective_std']:5.1f}  "
                  f"return {r['return_mean']:6.1f}  dis {r['dis_cost_mean']:6.1f}  tasks {r['tasks_done_mean']:4.1f}  "
                  f"p50 {1e3 * (r['latency_p50_s'] or 0):6.1f} ms")
PY
