# Multi-agent PPO (TorchRL's IPPOLoss / MAPPOLoss), the default rule. Every setting of the group,
# its default, bounds and meaning is smile_marl.algos.rule_configs.OnPolicyConfig (registered
# with Hydra's ConfigStore as algo/schema/ppo); values derived from them (iterations,
# minibatches, steps per batch) are computed in smile_marl.algos.config.derive.
# `smile-train --cfg job` prints the composed group; set any key from the command line
# (algo.lr=1e-4, algo.model.hidden=[128,128]).
defaults:
  - schema/ppo@_here_
  - _self_
