# The paper's comparison: every method on every robot, 1M frames, 3 seeds (5 for apodt, ppo and
# ippo on HalfCheetah). `smile-grid run` runs it; `smile-grid report` writes docs/results/.
# (.yml, not .yaml: these are smile-grid files, not Hydra config groups of smile-train)
root: runs/grid
frames: 1000000
envs: [halfcheetah, hopper, walker2d, swimmer]
methods: [ppo, apodt, ippo, mappo, podt, cem, a2c, reinforce, attention, ddpg]  # cheap first
seeds: [0, 1, 2]
extra_seeds:              # env -> method -> more seeds
  halfcheetah: {apodt: [3, 4], ppo: [3, 4], ippo: [3, 4]}
method_frames:            # DDPG: one update per frame, many times PPO's compute per frame
  ddpg: 300000            # (docs/benchmarks.md); this budget, stated in the results
results: docs/results     # smile-grid report's output: runs published there count as done
