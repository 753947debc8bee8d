# SAC for the whole robot (use with env.view=robot doi=none): CleanRL's sac_continuous_action
# settings for MuJoCo (https://docs.cleanrl.dev/rl-algorithms/sac/: batch 256, 256x256 MLPs,
# 5k random frames, one update per frame, actor lr 3e-4, critic and temperature lr 1e-3, the
# temperature tuned toward entropy -A, tau 0.005). Its settings (algo.sac.*) and every rule's
# (eval, checkpoint_every), with their defaults and bounds, are
# smile_marl.algos.rule_configs.SACConfig (algo/schema/sac in Hydra's ConfigStore).
defaults:
  - schema/sac@_here_
  - _self_
