# The cross-entropy method (the paper's CEM baseline) on a linear policy for the whole robot (use
# with env.view=robot doi=none). Its settings (algo.cem.*: population, elite_fraction, init_std,
# extra_std) and every rule's (eval, checkpoint_every), with their defaults and bounds, are
# smile_marl.algos.rule_configs.CEMConfig (algo/schema/cem in Hydra's ConfigStore).
defaults:
  - schema/cem@_here_
  - _self_
