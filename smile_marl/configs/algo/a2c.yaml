# A2C (the paper's "AC" baseline): TorchRL's A2CLoss, one gradient step per short batch.
# Starts from the on-policy schema (PPO's defaults, smile_marl.algos.rule_configs.OnPolicyConfig);
# only what differs is set here (CleanRL/SB3-style A2C on MuJoCo).
defaults:
  - schema/a2c@_here_
  - _self_

num_envs: 16
frames_per_batch: 128     # 8 steps x 16 robots per update
epochs: 1
minibatch_size: 128       # the whole batch, one step
lr: 7.0e-4
max_grad_norm: 0.5
entropy_coeff: 0.0
critic_coeff: 0.5
lmbda: 1.0                # n-step returns
checkpoint_every: 200
