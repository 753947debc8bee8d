# The cross-entropy method (the paper's CEM baseline) on a linear policy for the whole robot
# (use with env.view=robot doi=none). Starts from ppo.yaml for the shared keys (eval, checkpoints);
# the PPO-only keys are unused.
defaults:
  - ppo
  - _self_

loss: cem
checkpoint_every: 1       # generations between checkpoints
cem:
  population: 16          # candidates per generation, one episode each
  elite_fraction: 0.25    # the best 4 refit the search distribution
  init_std: 0.5           # initial std of every parameter
  extra_std: 0.05         # added to the std, decaying linearly to 0 over the run
