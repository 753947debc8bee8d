#!/usr/bin/env bash
# Tiny runs of every learning rule and DoI method, for bit-for-bit comparisons of two commits:
#   tools/numerics/run_set.sh REPO_DIR OUT_DIR [PYTHON]    (then tools/numerics/compare.py A B)
# REPO_DIR is a checkout (a `git worktree add --detach ../before <commit>` for the old side);
# PYTHON (default: this checkout's .venv) runs `-m smile_marl.algos.train` from REPO_DIR, so
# REPO_DIR's code and configs are the ones that run.
set -u
REPO=$1; OUT=$2; PY=${3:-$(cd "$(dirname "$0")/../.." && pwd)/.venv/bin/python}
mkdir -p "$OUT"; OUT=$(cd "$OUT" && pwd)
cd "$REPO"
# every rule's keys; the on-policy group's (OP) for PPO, A2C, REINFORCE and HAPPO only (CEM's and
# the off-policy rules' groups refuse them)
T="algo.eval.episodes=2 algo.checkpoint_every=1 env.max_cycles=100 total_frames=1536 logger=none threads=1"
OP="algo.num_envs=4 algo.frames_per_batch=512 algo.minibatch_size=256 algo.epochs=2"
run() { name=$1; shift; case " $* " in *" algo=cem "*|*" algo=ddpg "*|*" algo=td3 "*|*" algo=sac "*|*" algo=matd3 "*|*" algo=masac "*) op="";; *) op=$OP;; esac
  $PY -m smile_marl.algos.train $T $op "$@" run_dir="$OUT/$name" > "$OUT/$name.log" 2>&1; echo "$name rc=$?"; }
run apodt_hc doi=apodt
run podt_hopper doi=podt env=hopper
run attention_walker doi=attention env=walker2d
run mappo_swimmer doi=none algo.model.critic=centralized env=swimmer
run physical_hc doi=physical
run full_hopper doi=full env=hopper
run apodt_running doi=apodt doi.kwargs.target=running doi.kwargs.support=podt doi.kwargs.tau=0.5
run ppo_robot env.view=robot doi=none env=hopper
run a2c_robot env.view=robot doi=none algo=a2c
run reinforce_robot env.view=robot doi=none algo=reinforce env=swimmer
run cem env.view=robot doi=none algo=cem env=hopper
run ddpg env.view=robot doi=none algo=ddpg env=hopper algo.ddpg.learning_starts=300 algo.ddpg.log_every=250 algo.ddpg.hidden=[32,32] algo.ddpg.batch_size=64 total_frames=1000
O="learning_starts=300 log_every=250 hidden=[32,32] batch_size=64"
run td3 env.view=robot doi=none algo=td3 env=hopper $(for k in $O; do printf 'algo.td3.%s ' "$k"; done) total_frames=1000
run sac env.view=robot doi=none algo=sac env=hopper $(for k in $O; do printf 'algo.sac.%s ' "$k"; done) total_frames=1000
run matd3_apodt doi=apodt algo=matd3 env=hopper $(for k in $O graph_every=100 graph_batch=256; do printf 'algo.matd3.%s ' "$k"; done) total_frames=1000
run masac_podt doi=podt algo=masac env=hopper $(for k in $O graph_every=100 graph_batch=256; do printf 'algo.masac.%s ' "$k"; done) total_frames=1000
run happo_apodt doi=apodt algo=happo env=hopper
