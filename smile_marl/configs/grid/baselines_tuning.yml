# The once-per-robot tuning of the classic baselines (A2C, REINFORCE, CEM): each one's learning
# rate (A2C, REINFORCE: a third of and three times the default) or population (CEM: 64 against
# 16) on every robot, 2 seeds, at the grid's 1M frames; extended one step past each edge that
# won (A2C lr 6e-3, REINFORCE lr 1e-2, CEM 128 candidates), and then once more on the
# robots whose winner was still an edge (method_envs). The defaults' runs are the grid's own
# seeds 0-1 (copied into this root). Read in docs/tuning/baselines/README.md; what each robot
# adopts goes to configs/grid/methods.yml (per_env).
# `smile-grid run --grid configs/grid/baselines_tuning.yml --methods-file configs/grid/baselines_tuning_methods.yml`
root: runs/tuning_baselines
frames: 1000000
envs: [halfcheetah, hopper, walker2d, swimmer]
methods: [a2c, a2c_lr2.5e-4, a2c_lr2e-3, reinforce, reinforce_lr3e-4, reinforce_lr3e-3, cem,
          cem_pop64, a2c_lr6e-3, reinforce_lr1e-2, cem_pop128,  # these three: the edges
          a2c_lr1.8e-2, a2c_lr8e-5, reinforce_lr1e-4]  # the edges' edges, on one robot each
method_envs:
  a2c_lr1.8e-2: [halfcheetah]
  a2c_lr8e-5: [swimmer]
  reinforce_lr1e-4: [swimmer]
seeds: [0, 1]
results: docs/tuning/baselines
