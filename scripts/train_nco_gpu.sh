#!/usr/bin/env bash
# The large nco run in one command, for a machine with a GPU (device = "auto" picks cuda):
# behaviour cloning on the committed labels, then shared-baseline fine-tuning from its best
# weights. Both stages resume (rerun the script after an interruption). On a CPU it runs too,
# only slower. Usage: scripts/train_nco_gpu.sh [RUNS_DIR]   (default runs/)
set -euo pipefail
runs="${1:-runs}"
py="${PYTHON:-.venv/bin/python}"
stage() {  # config, out, extra --set flags...
  local cfg="$1" out="$2"; shift 2
  if [ -f "$out/resume.pt" ] || [ -f "$out/last.pt" ]; then
    "$py" -m mrta_opt train --config "$cfg" -o "$out" --resume "$@"
  else
    "$py" -m mrta_opt train --config "$cfg" -o "$out" "$@"
  fi
}
stage learned/configs/nco/nco-clone.toml "$runs/nco-clone" --set clone_batch=256 --set lr=6e-4 --set eval_every=100 --set steps=6000
stage learned/configs/nco/nco-finetune.toml "$runs/nco-finetune" --set "init=\"$runs/nco-clone/checkpoint.pt\"" \
  --set batch_cells=2097152 --set min_batch=32 --set steps=3000
echo "best weights: $runs/nco-finetune/checkpoint.pt (cloned: $runs/nco-clone/checkpoint.pt)"
