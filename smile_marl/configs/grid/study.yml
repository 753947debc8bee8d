# The fresh-seed study (docs/study/PREREGISTRATION.md): seeds 100-104 (HalfCheetah 100-109), never
# used for any choice; 1M frames; runs ordered seed by seed. Run on the registered commit only
# (docs/study/README.md says how).
root: runs/study
frames: 1000000
envs: [halfcheetah, walker2d, hopper, swimmer, ant]
methods: [ppo, mappo, full_central, attention, apodt, apodt_paper]
seeds: [100, 101, 102, 103, 104]
extra_seeds:
  halfcheetah: {ppo: [105, 106, 107, 108, 109], mappo: [105, 106, 107, 108, 109],
                full_central: [105, 106, 107, 108, 109], attention: [105, 106, 107, 108, 109],
                apodt: [105, 106, 107, 108, 109], apodt_paper: [105, 106, 107, 108, 109]}
method_envs:
  full_central: [halfcheetah, walker2d, hopper, ant]
  attention: [halfcheetah, walker2d, hopper]
  apodt_paper: [halfcheetah, walker2d, hopper, swimmer]
results: docs/study          # runs whose final evaluation is in docs/study/results.csv are done
results_table: results.csv   # (derived from docs/study/runs/*.json); on the frozen worktree pass
                             # --results <main checkout>/docs/study, where the exports land
