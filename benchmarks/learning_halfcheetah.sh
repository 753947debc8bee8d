#!/usr/bin/env bash
# The 1M-frame learning comparison on HalfCheetah: A-PODT, IPPO and
# single-agent PPO on the same dynamics (the robot view), seeds 0-2, one run at a time.
# Resumable: a finished run (eval.json) is skipped, a killed run is continued with resume=true.
# Then: python benchmarks/learning_report.py
# METHODS="apodt none ppo" SEEDS="0 1 2" FRAMES=1000000 select the runs.
set -u
cd "$(dirname "$0")/.."
FRAMES=${FRAMES:-1000000}
METHODS=${METHODS:-apodt none ppo}
SEEDS=${SEEDS:-0 1 2}
mkdir -p runs/learning
for seed in $SEEDS; do
  for method in $METHODS; do
    case $method in
      ppo) args="doi=none env.view=robot" ;;  # one agent for the whole robot
      *) args="doi=$method" ;;
    esac
    dir="runs/learning/halfcheetah__${method}__${seed}"
    if [ -f "$dir/eval.json" ]; then echo "done: $dir"; continue; fi
    resume=false; [ -f "$dir/checkpoint.pt" ] && resume=true
    echo "run: $dir (resume=$resume)"
    # shellcheck disable=SC2086
    .venv/bin/smile-train env=halfcheetah $args seed=$seed total_frames=$FRAMES \
      run_dir="$dir" resume=$resume logger=csv > "$dir.log" 2>&1 || echo "failed: $dir"
  done
done
