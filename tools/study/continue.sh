#!/usr/bin/env bash
# Continue the study (docs/study) after a session or a machine ended: one command, run from main.
#
#   tools/study/continue.sh [--root DIR] [--worktree DIR] [--export-every S] [--commit]
#
# 1. the registered commit's worktree with its locked venv (created if missing: docs/study/README.md,
#    "Running it");
# 2. its grid, in the background, unless one already runs on --root (it skips exported runs and
#    resumes interrupted ones);
# 3. an export loop (unless one already runs): every --export-every seconds (default 600), finished
#    runs are exported into docs/study (runs/, curves/, results.csv); with --commit, committed too,
#    those paths only (`git commit -- <paths>`: other staged work stays staged).
# Logs: <root>.log (the grid) and <root>.export.log (the loop). Stop with `smile-grid stop --root DIR`
# (the runs finish) and `pkill -f tools/study/export_loop.sh`.
set -euo pipefail
main=$(git rev-parse --show-toplevel)
cd "$main"
root=$(realpath -m "$main/../study_runs")
worktree=$(realpath -m "$main/../study")
every=600
commit=0
while [ $# -gt 0 ]; do
  case "$1" in
    --root) root=$(realpath -m "$2"); shift 2 ;;
    --worktree) worktree=$(realpath -m "$2"); shift 2 ;;
    --export-every) every="$2"; shift 2 ;;
    --commit) commit=1; shift ;;
    *) echo "continue.sh: unknown argument '$1' (expected --root, --worktree, --export-every, --commit)" >&2; exit 2 ;;
  esac
done
case "$every" in ''|*[!0-9]*) echo "continue.sh: --export-every: expected whole seconds, got '$every'" >&2; exit 2 ;; esac

registered=$(grep -o '[0-9a-f]\{40\}' docs/study/REGISTRATION.md | head -1)
if [ ! -d "$worktree" ]; then
  git worktree add --detach "$worktree" "$registered"
fi
head=$(git -C "$worktree" rev-parse HEAD)
if [ "$head" != "$registered" ]; then
  echo "continue.sh: $worktree is at $head, not the registered commit $registered" >&2
  exit 2
fi
if [ ! -x "$worktree/.venv/bin/smile-grid" ]; then
  python3 -m venv "$worktree/.venv"
  "$worktree/.venv/bin/pip" install -q -r "$worktree/docs/study/requirements.txt"
  "$worktree/.venv/bin/pip" install -q --no-deps -e "$worktree"
fi

grid=(run --grid configs/grid/study.yml --methods-file configs/grid/study_methods.yml
      --root "$root" --results "$main/docs/study" --jobs 2 --threads 1)
if pgrep -f -- "smile-grid run .*--root $root( |$)" > /dev/null; then
  echo "continue.sh: a study grid already runs on $root"
else
  (cd "$worktree" && setsid nohup .venv/bin/smile-grid "${grid[@]}" >> "$root.log" 2>&1 < /dev/null &)
  echo "continue.sh: study grid started on $root (log: $root.log)"
fi

if pgrep -f -- "tools/study/export_loop.sh $root " > /dev/null; then
  echo "continue.sh: an export loop already runs for $root"
else
  setsid nohup tools/study/export_loop.sh "$root" "$every" "$commit" >> "$root.export.log" 2>&1 < /dev/null &
  echo "continue.sh: export loop started, every $every s (log: $root.export.log)"
fi
