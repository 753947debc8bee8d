# MASAC on the joint agents (env.view=joints, every doi= method): one tanh-Gaussian actor per
# joint on its DoI-weighted observation, twin critics on the robot's state and the joint action,
# one temperature for the team. SAC's settings are CleanRL's sac_continuous_action for MuJoCo,
# as algo=sac's (https://docs.cleanrl.dev/rl-algorithms/sac/: batch 256, 256x256 MLPs, 5k random
# frames, one update per frame, actor lr 3e-4, critic and temperature lr 1e-3, the temperature
# tuned toward entropy -(the robot's controls), tau 0.005); the DoI predictors and PODT's graph
# as algo=matd3's. Its settings (algo.masac.*) with their defaults and bounds are
# smile_marl.algos.rule_configs.MASACConfig (algo/schema/masac in Hydra's ConfigStore).
defaults:
  - schema/masac@_here_
  - _self_
