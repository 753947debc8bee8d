# DDPG (the paper's off-policy baseline) on the whole robot, TorchRL's DDPGLoss, one update per
# frame; CleanRL's ddpg_continuous_action settings, except that the actor and the targets update
# every step (Lillicrap et al.; CleanRL delays them to every 2nd). Use with env.view=robot doi=none.
# Its own keys only, and the two every rule has (eval, checkpoint_every).
loss: ddpg
eval:
  episodes: 5
  every: 0                # frames between evaluations, logged as eval/return_mean (0: only at the end)
checkpoint_every: 10      # log rows (of log_every frames) between checkpoints
ddpg:
  num_envs: 1             # robots stepped together (as many updates follow each step)
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 25000  # uniform random actions before this many frames
  actor_lr: 3.0e-4
  critic_lr: 3.0e-4
  polyak_tau: 0.005
  exploration_noise: 0.1  # Gaussian, times half the control range
  hidden: [256, 256]
  log_every: 5000         # frames per metrics.csv row
