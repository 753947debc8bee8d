# A-PODT (eq. 4-5): attention whose gradient is pulled toward the PODT graph. Tuned on seeds 0-4
# (docs/tuning/README.md): attention over all joints (eq. 2 as written) with tau = 0.1 beat the
# sparse support with tau = 0.5 on every paired seed tried; MAPPO's centralised critic on the
# robot state beat the decentralised one on ŝ_i on 4 of 5 paired seeds when adopted (HalfCheetah
# twice, Hopper, Walker2d; lost on Swimmer), 10 of 14 with every seed since (docs/results): with
# the on-policy rules, configs/doi_algo/apodt_<rule>.yaml sets algo.model.critic=centralized.
method: apodt
kwargs:
  tau: 0.1
  top_k: auto            # links per joint: auto = min(2, n_joints - 1), or an int
  target: transition     # transition: each sample's PODT errors (state-dependent); running: PODT's running graph
  support: dense         # dense: all pairs (O(n^2)); podt: only the PODT links (O(n*k), cheaper)
  scale: raw             # raw: eq. 5 as written; matched: alignment gradient at the policy's norm
  feature_dim: 16
  key_dim: 8
  value_dim: 4
  hidden: [32]
  predictor_hidden: [64]
  ema: 0.1
  local_skip: false      # true: ŝ_i also holds the raw s_i (not in eq. 3)
