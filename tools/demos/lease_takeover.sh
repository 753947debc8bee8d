#!/usr/bin/env bash
# A run dir's lease across hosts, as a user meets it (root: `unshare --uts` gives a process
# another host name on this machine, sharing its files, as a second node sharing NFS would):
#   sudo tools/demos/lease_takeover.sh [VENV]
# A trainer on "node-b" is killed with SIGKILL (its host "died"); a resume here is refused while
# its lease lives, and takes the run over once the lease's 10 s timeout has passed.
set -u
VENV=${1:-$(cd "$(dirname "$0")/../.." && pwd)/.venv}
W=$(mktemp -d); cd "$W"
T="env=hopper doi=none algo.num_envs=4 algo.frames_per_batch=512 algo.minibatch_size=256 algo.epochs=2 algo.checkpoint_every=1 total_frames=204800 threads=1 progress=false logger=none run_dir=$W/run"
export SMILE_LEASE_TIMEOUT=10
unshare --uts sh -c "hostname node-b; exec $VENV/bin/smile-train $T" > nodeb.log 2>&1 &
P=$!; sleep 15
echo "lease: $(cat run/.smile-train.lease)"
kill -9 $P; wait $P 2>/dev/null; echo "node-b's trainer killed (SIGKILL) at $(date +%T)"
"$VENV/bin/smile-train" $T resume=true 2>&1 | tail -1; echo "exit ${PIPESTATUS[0]}"
sleep 11; echo "after the timeout, $(date +%T):"
timeout 20 "$VENV/bin/smile-train" $T resume=true 2>&1 | grep "took over"
ls -a run | grep lease
python3 -c "import csv; r=[int(x['iteration']) for x in csv.DictReader(open('run/metrics.csv'))]; print(len(r), 'metrics rows,', len(set(r)), 'distinct iterations')"
