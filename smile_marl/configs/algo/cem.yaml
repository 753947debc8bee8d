# The cross-entropy method (the paper's CEM baseline) on a linear policy for the whole robot
# (use with env.view=robot doi=none). Its own keys only, and the two every rule has (eval,
# checkpoint_every).
loss: cem
eval:
  episodes: 5
  every: 0                # frames between evaluations, logged as eval/return_mean (0: only at the end)
checkpoint_every: 1       # generations between checkpoints
cem:
  population: 16          # candidates per generation, one episode each
  elite_fraction: 0.25    # the best 4 refit the search distribution
  init_std: 0.5           # initial std of every parameter
  extra_std: 0.05         # added to the std, decaying linearly to 0 over the run
