# REINFORCE with a learned value baseline: TorchRL's ReinforceLoss, one gradient step per batch.
# Starts from the on-policy schema (PPO's defaults, smile_marl.algos.rule_configs.OnPolicyConfig);
# only what differs is set here.
defaults:
  - schema/reinforce@_here_
  - _self_

num_envs: 16
frames_per_batch: 2048    # 128 steps x 16 robots per update
epochs: 1
minibatch_size: 2048      # the whole batch, one step
lr: 1.0e-3
lmbda: 1.0                # Monte-Carlo returns (bootstrapped only at truncation)
checkpoint_every: 20
