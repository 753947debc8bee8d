# TD3 for the whole robot (use with env.view=robot doi=none): CleanRL's td3_continuous_action
# settings for MuJoCo (https://docs.cleanrl.dev/rl-algorithms/td3/: batch 256, 256x256 MLPs,
# 25k random frames, one update per frame, policy noise 0.2 clipped at 0.5, the actor and the
# targets every 2nd update, tau 0.005, lr 3e-4). Its settings (algo.td3.*) and every rule's
# (eval, checkpoint_every), with their defaults and bounds, are
# smile_marl.algos.rule_configs.TD3Config (algo/schema/td3 in Hydra's ConfigStore).
defaults:
  - schema/td3@_here_
  - _self_
