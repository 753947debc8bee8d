# Fixed weights from the robot's kinematic adjacency (taken from the env).
method: physical
kwargs:
  hops: 1
  self_weight: 1.0
