# HAPPO (HARL's happo; Kuba et al., 2022) on the joint agents (env.view=joints, every doi=
# method): the on-policy group with PPO's defaults (ppo.yaml), the agents updated one after
# another in a random order each iteration, each weighted by the ratios of those before it; the
# centralised critic V(s) and heterogeneous agents (share_params=false) are required. Its
# settings with their defaults and bounds are smile_marl.algos.rule_configs.HAPPOConfig
# (algo/schema/happo in Hydra's ConfigStore).
defaults:
  - schema/happo@_here_
  - _self_
