# DDPG for the whole robot (use with env.view=robot doi=none), CleanRL's ddpg_continuous_action
# settings for MuJoCo. Its settings (algo.ddpg.*) and every rule's (eval, checkpoint_every), with
# their defaults and bounds, are smile_marl.algos.rule_configs.DDPGConfig (algo/schema/ddpg in
# Hydra's ConfigStore).
defaults:
  - schema/ddpg@_here_
  - _self_
