# REINFORCE with a learned value baseline: TorchRL's ReinforceLoss, one gradient step per batch.
# Starts from ppo.yaml; only what differs is set here.
defaults:
  - ppo
  - _self_

loss: reinforce
num_envs: 16
frames_per_batch: 2048    # 128 steps x 16 robots per update
epochs: 1
minibatch_size: 2048      # the whole batch, one step
lr: 1.0e-3
lmbda: 1.0                # Monte-Carlo returns (bootstrapped only at truncation)
checkpoint_every: 20
