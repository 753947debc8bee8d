# Methods of the off-policy grid (configs/grid/offpolicy.yml): each rule at its defaults
# (configs/algo/<rule>.yaml: CleanRL's settings), evaluated every 10% of the budget.
td3:          # TD3 for the whole robot
  overrides: [env.view=robot, doi=none, algo=td3, algo.eval.every=30000, algo.eval.episodes=10]
sac:          # SAC for the whole robot
  overrides: [env.view=robot, doi=none, algo=sac, algo.eval.every=30000, algo.eval.episodes=10]
matd3:        # one TD3 actor per joint, central twin critics, no graph
  overrides: [doi=none, algo=matd3, algo.eval.every=30000, algo.eval.episodes=10]
matd3_full:   # ... every joint seeing every joint (the all-to-all control)
  overrides: [doi=full, algo=matd3, algo.eval.every=30000, algo.eval.episodes=10]
matd3_apodt:  # ... with the A-PODT graph (configs/doi/apodt.yaml)
  overrides: [doi=apodt, algo=matd3, algo.eval.every=30000, algo.eval.episodes=10]
masac:        # one SAC actor per joint, central twin critics, no graph
  overrides: [doi=none, algo=masac, algo.eval.every=30000, algo.eval.episodes=10]
masac_apodt:  # ... with the A-PODT graph
  overrides: [doi=apodt, algo=masac, algo.eval.every=30000, algo.eval.episodes=10]
happo:        # HAPPO, no graph
  overrides: [doi=none, algo=happo, algo.eval.every=30000, algo.eval.episodes=10]
happo_apodt:  # HAPPO with the A-PODT graph
  overrides: [doi=apodt, algo=happo, algo.eval.every=30000, algo.eval.episodes=10]
