# BenchMARL task: smile/Walker2dJoints-v0, one agent per joint (smile_marl.integrations.benchmarl).
env_id: smile/Walker2dJoints-v0
max_cycles: 1000          # steps per episode (Gymnasium's TimeLimit), and per evaluation rollout
kwargs: {}                # the robot's arguments (make_torchrl_env): view, ctrl_cost_weight, ...
