# PODT: links to the top_k joints each joint predicts worst (running estimate).
method: podt
kwargs:
  top_k: auto            # links per joint: auto = min(2, n_joints - 1), or an int
  hidden: [64]
  ema: 0.1
