#!/usr/bin/env bash
# The off-policy learners' exploratory learning runs (issue #32; seeds 0-2 are tuning seeds,
# never reported as a result): td3, sac, matd3 (none, full, apodt), masac (none, apodt) on
# HalfCheetah and Hopper at 300k frames, each run on one thread, JOBS side by side.
# Resumable: a finished run (eval.json) is skipped, a killed one continued with resume=true.
# Run it from a frozen worktree with its own venv (its versions: docs/results/offpolicy/).
#   RULES="td3 matd3:none" ENVS="hopper" SEEDS="0" FRAMES=300000 JOBS=2 benchmarks/learning_offpolicy.sh
set -u
cd "$(dirname "$0")/.."
FRAMES=${FRAMES:-300000}
RULES=${RULES:-td3 sac matd3:none matd3:full matd3:apodt masac:none masac:apodt}
ENVS=${ENVS:-halfcheetah hopper}
SEEDS=${SEEDS:-0 1 2}
JOBS=${JOBS:-2}
OUT=${OUT:-runs/offpolicy}
mkdir -p "$OUT"
one() {  # env rule[:doi] seed
  local env=$1 spec=$2 seed=$3 rule=${2%%:*} doi=${2#*:}
  if [ "$rule" = "$doi" ]; then args="env.view=robot doi=none"; name=$rule
  else args="doi=$doi"; name="${rule}_${doi}"; fi
  local dir="$OUT/${env}__${name}__${seed}"
  if [ -f "$dir/eval.json" ]; then echo "done: $dir"; return; fi
  local resume=false; [ -f "$dir/checkpoint.pt" ] && resume=true
  echo "run: $dir (resume=$resume)"
  # shellcheck disable=SC2086
  .venv/bin/smile-train env=$env algo=$rule $args seed=$seed total_frames=$FRAMES threads=1 \
    algo.eval.every=$((FRAMES / 10)) algo.eval.episodes=10 progress=false \
    run_dir="$dir" resume=$resume logger=csv > "$dir.log" 2>&1 || echo "failed: $dir"
}
for seed in $SEEDS; do for env in $ENVS; do for spec in $RULES; do
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do sleep 5; done
  one "$env" "$spec" "$seed" &
done; done; done
wait
