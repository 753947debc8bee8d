# smile/ManySegmentSwimmerJoints-v0
name: many_swimmer
id: smile/ManySegmentSwimmerJoints-v0
gamma: 0.9999               # discount (Swimmer needs ~0.9999)
max_cycles: 1000
view: joints              # joints: one agent per joint; robot: one agent for the whole robot (with doi=none: single-agent PPO)
partition: joints          # joints: one agent per joint; a MaMuJoCo name (2x3, ...) or [[joint, ...], ...]: one agent per group (view=joints)
kwargs:
  n_segments: 10
