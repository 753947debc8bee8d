# ATTENTION (eq. 2-3): dense, learned, per state.
method: attention
kwargs:
  feature_dim: 16
  key_dim: 8
  value_dim: 4
  hidden: [32]
  local_skip: false      # true: ŝ_i also holds the raw s_i (not in eq. 3)
