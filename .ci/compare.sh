#!/usr/bin/env bash
# CI solver comparison: every available static solver on instances/tiny + instances/small,
# 1 s per solve, 1 seed, report in reports/ci/. Exits non-zero on an infeasible plan, exact
# solvers disagreeing on a proven optimum, or any run beating a proven optimum.
# Budget: 20 instances x 12 solvers x 1 s / 2 workers ~ 2 min of solver time.
set -euo pipefail
cd "$(dirname "$0")/.."
export MPLBACKEND=Agg CI="${CI:-1}"
exec .venv/bin/python -m mrta_opt.bench.ci --out reports/ci --time-limit 1 "$@"
