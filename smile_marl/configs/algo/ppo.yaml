# Multi-agent PPO (TorchRL's IPPOLoss / MAPPOLoss). Values derived from these are computed in
# smile_marl.algos.config.derive (iterations, minibatches, steps per batch).
loss: ppo                 # ppo | a2c | reinforce (TorchRL's PPO, A2C and REINFORCE losses)
num_envs: 16              # robots stepped per call by the batched env
frames_per_batch: 4096    # frames collected per iteration (a multiple of num_envs)
epochs: 10                # PPO epochs per batch
minibatch_size: 512       # frames per minibatch (<= frames_per_batch)
lr: 3.0e-4
anneal_lr: true           # linear decay to 0 over the run
max_grad_norm: 0.5
clip_epsilon: 0.2
entropy_coeff: 0.0
critic_coeff: 0.5
lmbda: 0.95
normalize_advantage: true
normalize_observations: true   # running mean/std of ("joint","observation"), updated per batch
scale_rewards: true            # divide rewards by the running std of the discounted return
predictor_lr: 1.0e-3           # Adam's lr for a DoI method's own predictors (PODT's, A-PODT's)
model:
  hidden: [64, 64]
  activation: tanh
  share_params: false     # one actor/critic per joint (batched weights) or one shared + agent id
  init_log_std: -0.5
  critic: decentralized   # decentralized: a value per agent on its ŝ_i (IPPO); centralized: one
                          # value of the robot's state for all agents (MAPPO); doi=apodt sets it
eval:
  episodes: 5
  every: 0                # frames between evaluations, logged as eval/return_mean (0: only at the end)
checkpoint_every: 5       # iterations between checkpoints (always one at the end)
