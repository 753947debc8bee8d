# MATD3 on the joint agents (env.view=joints, every doi= method): one actor per joint on its
# DoI-weighted observation, twin critics on the robot's state and the joint action. TD3's
# settings are CleanRL's td3_continuous_action for MuJoCo, as algo=td3's
# (https://docs.cleanrl.dev/rl-algorithms/td3/: batch 256, 256x256 MLPs, 25k random frames, one
# update per frame, policy noise 0.2 clipped at 0.5, the actors and the targets every 2nd
# update, tau 0.005, lr 3e-4); the DoI predictors' lr is the on-policy rules' (1e-3), PODT's
# graph folds the latest 4096 transitions every 1000 updates (about the on-policy loop's
# batch and rate). Its settings (algo.matd3.*) with their defaults and bounds are
# smile_marl.algos.rule_configs.MATD3Config (algo/schema/matd3 in Hydra's ConfigStore).
defaults:
  - schema/matd3@_here_
  - _self_
