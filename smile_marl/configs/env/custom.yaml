# smile/CustomJoints-v0: your own robot, any MJCF with a free or planar root
#   smile-train env=custom env.xml_file=/path/to/my_robot.xml
name: custom
id: smile/CustomJoints-v0
gamma: 0.99               # discount
max_cycles: 1000
view: joints              # joints: one agent per joint; robot: one agent for the whole robot (with doi=none: single-agent PPO)
partition: joints          # joints: one agent per joint; a MaMuJoCo name (2x3, ...) or [[joint, ...], ...]: one agent per group (view=joints)
xml_file: null            # your MJCF file (null: the crawler that ships with smile_marl); an absolute path resumes from anywhere
kwargs:                   # the robot's arguments (smile_marl.envs.custom_joints_v0): frame_skip, ctrl_cost_weight, healthy_z_range, ...
  xml_file: ${env.xml_file}
