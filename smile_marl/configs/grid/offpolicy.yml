# The off-policy learners' exploratory learning runs (issue #32): TD3 and SAC for the whole
# robot, MATD3 and MASAC per joint with and without the graph, 300k frames, the tuning seeds
# 0-2 (never reported as a result). benchmarks/learning_offpolicy.sh runs the same cells with
# the frozen worktree's venv; this grid runs them with smile-grid:
# `smile-grid run --grid configs/grid/offpolicy.yml --methods-file configs/grid/offpolicy_methods.yml --jobs 2`
root: runs/offpolicy
frames: 300000
envs: [halfcheetah, hopper]
methods: [td3, sac, matd3, matd3_full, matd3_apodt, masac, masac_apodt, happo, happo_apodt]
seeds: [0, 1, 2]
results: docs/results/offpolicy
