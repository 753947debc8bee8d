#!/usr/bin/env bash
# tools/study/export_loop.sh ROOT EVERY COMMIT: every EVERY seconds, export the study's finished runs
# under ROOT into docs/study; with COMMIT=1, commit those paths alone. Started by continue.sh.
set -u
root=$1 every=$2 commit=$3
cd "$(git rev-parse --show-toplevel)"
paths=(docs/study/runs docs/study/curves docs/study/results.csv)
while sleep "$every"; do
  echo "$(date +%T) $(.venv/bin/python -m smile_marl.study export --root "$root" 2>&1 | tail -1)"
  if [ "$commit" = 1 ] && [ -n "$(git status --porcelain -- "${paths[@]}")" ]; then
    n=$(ls docs/study/runs/*.json | wc -l)
    git add -- "${paths[@]}" \
      && git commit -q -m "Study (#21): finished runs exported ($n of 160)" -- "${paths[@]}" \
      && echo "$(date +%T) committed ($n of 160)"
  fi
done
