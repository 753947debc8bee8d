# Variants of the classic baselines' defaults (configs/algo/a2c.yaml, reinforce.yaml, cem.yaml)
# for their tuning run (configs/grid/baselines_tuning.yml).
a2c:               # the default: lr 7e-4 (linearly annealed), 16 robots x 8 steps per update
  overrides: [env.view=robot, doi=none, algo=a2c]
a2c_lr2.5e-4:
  overrides: [env.view=robot, doi=none, algo=a2c, algo.lr=2.5e-4]
a2c_lr2e-3:
  overrides: [env.view=robot, doi=none, algo=a2c, algo.lr=2.0e-3]
a2c_lr6e-3:        # the sweep extended: 2e-3, its edge, won on three robots
  overrides: [env.view=robot, doi=none, algo=a2c, algo.lr=6.0e-3]
a2c_lr1.8e-2:      # extended again on HalfCheetah, where 6e-3 won at the edge (the second extension)
  overrides: [env.view=robot, doi=none, algo=a2c, algo.lr=1.8e-2]
a2c_lr8e-5:        # extended down on Swimmer, where 2.5e-4 won at the edge (the second extension)
  overrides: [env.view=robot, doi=none, algo=a2c, algo.lr=8.0e-5]
reinforce:         # the default: lr 1e-3 (linearly annealed), 16 robots x 128 steps per update
  overrides: [env.view=robot, doi=none, algo=reinforce]
reinforce_lr3e-4:
  overrides: [env.view=robot, doi=none, algo=reinforce, algo.lr=3.0e-4]
reinforce_lr3e-3:
  overrides: [env.view=robot, doi=none, algo=reinforce, algo.lr=3.0e-3]
reinforce_lr1e-2:  # the sweep extended: 3e-3, its edge, won on HalfCheetah
  overrides: [env.view=robot, doi=none, algo=reinforce, algo.lr=1.0e-2]
reinforce_lr1e-4:  # extended down on Swimmer, where 3e-4 won at the edge (the second extension)
  overrides: [env.view=robot, doi=none, algo=reinforce, algo.lr=1.0e-4]
cem:               # the default: 16 candidates per generation, the best 4 refit
  overrides: [env.view=robot, doi=none, algo=cem]
cem_pop64:         # 64 candidates, the best 16 (the same elite fraction), 4x fewer generations
  overrides: [env.view=robot, doi=none, algo=cem, algo.cem.population=64]
cem_pop128:        # the sweep extended: 64, its edge, won on every robot
  overrides: [env.view=robot, doi=none, algo=cem, algo.cem.population=128]
