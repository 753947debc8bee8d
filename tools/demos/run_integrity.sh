#!/usr/bin/env bash
# Run-dir integrity, case by case, as a user meets it:
#   tools/demos/run_integrity.sh [VENV]      (VENV: a venv with .[train] installed; default .venv)
# Every case prints the command and what it printed, with its exit status. Tiny runs, ~3 min.
set -u
cd "$(dirname "$0")/../.."
VENV=${1:-.venv}
BIN=$(cd "$VENV/bin" && pwd)
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
TINY="algo.num_envs=4 algo.frames_per_batch=512 algo.minibatch_size=256 algo.epochs=1 algo.eval.episodes=2 env.max_cycles=100 logger=none progress=false"

say() { printf '\n### %s\n' "$*"; }
show() {  # show CMD...: run it, print its output (last lines) and exit status
  printf '$ %s\n' "$*" | sed "s#$W#\$W#g; s#$BIN/##g"
  "$@" > "$W/out" 2>&1; rc=$?
  tail -n 4 "$W/out" | sed "s#$W#\$W#g"
  echo "[exit $rc]"
}
train() { "$BIN/smile-train" $TINY "$@"; }

say "a run to play with"
show train env=hopper total_frames=1024 run_dir="$W/run"
ls "$W/run" | tr '\n' ' '; echo

say "1. a checkpoint carrying a pickle payload never runs it"
"$BIN/python" - "$W" <<'EOF'
import os, pickle, sys
w = sys.argv[1]
class Payload:
    def __reduce__(self):
        return (os.system, (f"touch {w}/PWNED",))
os.makedirs(f"{w}/evil", exist_ok=True)
for name in ("config.yaml",):
    open(f"{w}/evil/{name}", "w").write(open(f"{w}/run/{name}").read())
with open(f"{w}/evil/checkpoint.pt", "wb") as f:
    pickle.dump({"policy": Payload()}, f)
EOF
show "$BIN/smile-explain" "$W/evil"
show train env=hopper total_frames=1536 run_dir="$W/evil" resume=true
show "$BIN/python" -c "from smile_marl.algos.trained import load_trained; load_trained('$W/evil')"
[ -e "$W/PWNED" ] && echo "PAYLOAD RAN" || echo "payload never ran (no \$W/PWNED)"

say "2. a fresh run into a run dir with run files is refused; overwrite=true moves them aside"
show train env=hopper total_frames=1024 run_dir="$W/run"
show train env=hopper total_frames=1024 run_dir="$W/run" overwrite=true
ls "$W/run/replaced"/*/ | tr '\n' ' '; echo

say "3. one writer per run dir: a second smile-train on a live run dir; SIGKILL leaves no lock"
LONG="env=hopper total_frames=30720 algo.checkpoint_every=1 run_dir=$W/live"
( exec "$BIN/smile-train" $TINY $LONG ) > "$W/first.log" 2>&1 &
first=$!  # the trainer itself (exec), so that kill -9 kills it
while [ "$( { [ -f "$W/live/metrics.csv" ] && wc -l < "$W/live/metrics.csv"; } || echo 0)" -lt 4 ]; do sleep 0.2; done
show train $LONG resume=true
kill -9 $first; wait $first 2>/dev/null
echo "killed the first trainer (pid $first) with SIGKILL at iteration $(tail -n 1 "$W/live/metrics.csv" | cut -d, -f1)"
show train $LONG resume=true
its=$(tail -n +2 "$W/live/metrics.csv" | cut -d, -f1)
echo "metrics.csv: $(echo "$its" | wc -l) rows, $(echo "$its" | sort -u | wc -l) distinct iterations ($(echo "$its" | head -1)..$(echo "$its" | tail -1)), for 60 iterations"

say "4. a resume is the same run: changed settings are refused; booleans are booleans"
show train env=hopper total_frames=2048 run_dir="$W/run" resume=true algo.frames_per_batch=256
show train env=hopper total_frames=2048 run_dir="$W/run" resume=no
show train env=hopper total_frames=2048 run_dir="$W/run" resume=true

say "5. user errors are one line, exit 2"
show train +algo.learning_rate=1 run_dir="$W/x"
show train seed=-1 run_dir="$W/x"
show train algo=nope run_dir="$W/x"
printf 'envs: [hopper\n' > "$W/bad_grid.yml"
show "$BIN/smile-grid" run --grid "$W/bad_grid.yml"
SMILE_DEBUG=1 "$BIN/smile-train" seed=-1 run_dir="$W/x" 2>&1 | grep -c Traceback | sed 's/^/SMILE_DEBUG=1 tracebacks: /'

say "6. the grid's inputs are checked"
printf 'root: %s/g\nframes: 1024\nenvs: [hopper]\nmethods: ["../../x"]\nseeds: [0]\n' "$W" > "$W/grid.yml"
printf '"../../x":\n  overrides: [doi=none]\n' > "$W/methods.yml"
show "$BIN/smile-grid" status --grid "$W/grid.yml" --methods-file "$W/methods.yml"

say "7. algo.eval.every evaluates on a frame schedule (evals.jsonl, eval/return_mean)"
show train env=hopper total_frames=2048 algo.eval.every=1024 run_dir="$W/ev"
cut -c1-80 "$W/ev/evals.jsonl"
