# @package _global_
# A-PODT with the on-policy rule reinforce: MAPPO's centralised critic on the robot state, A-PODT's tuned
# setting (configs/doi/apodt.yaml says why). config.yaml picks this file for doi=apodt algo=reinforce
# (the optional doi_algo group: <doi>_<algo>); the coordination graph then serves the actors only.
algo:
  model:
    critic: centralized
