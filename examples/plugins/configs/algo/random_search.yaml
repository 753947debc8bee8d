# Basic random search (ARS V2) on a linear policy for the whole robot (use with env.view=robot
# doi=none). Needs plugins=[.../smile_plugin_example.py]. Its own keys under random_search, and
# the two every learning rule has (eval, checkpoint_every).
loss: random_search
eval:
  episodes: 5
  every: 0                # frames between evaluations (0: only at the end)
checkpoint_every: 1
random_search:
  directions: 8           # perturbations per iteration, each played + and -
  step_size: 0.02         # alpha
  noise: 0.03             # nu
