# Basic random search (ARS V2) on a linear policy for the whole robot (use with env.view=robot
# doi=none). Needs plugins=[.../smile_plugin_example.py]. Starts from ppo.yaml for the shared
# keys (evaluation, checkpoints); its own keys are under random_search.
defaults:
  - ppo
  - _self_

loss: random_search
checkpoint_every: 1
random_search:
  directions: 8           # perturbations per iteration, each played + and -
  step_size: 0.02         # alpha
  noise: 0.03             # nu
