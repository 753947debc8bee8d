#!/usr/bin/env bash
# The 1M-frame learning comparison on HalfCheetah (issue: smile-train, item 7): A-PODT and IPPO,
# seeds 0-2, one run at a time. Resumable: a finished run (eval.json) is skipped, a killed run
# is continued with resume=true. Then: python benchmarks/learning_report.py
set -u
cd "$(dirname "$0")/.."
FRAMES=${FRAMES:-1000000}
for seed in 0 1 2; do
  for doi in apodt none; do
    dir="runs/learning/halfcheetah__${doi}__${seed}"
    if [ -f "$dir/eval.json" ]; then echo "done: $dir"; continue; fi
    resume=false; [ -f "$dir/checkpoint.pt" ] && resume=true
    echo "run: $dir (resume=$resume)"
    .venv/bin/smile-train env=halfcheetah doi=$doi seed=$seed total_frames=$FRAMES \
      run_dir="$dir" resume=$resume logger=csv > "$dir.log" 2>&1 || echo "failed: $dir"
  done
done
