# The tuning run of smile-train's PPO settings (docs/training.md, "Tuning"): A-PODT on HalfCheetah,
# 1M frames, 2 seeds, the default against cheaper collection and update settings.
# `smile-grid run --grid configs/grid/tuning.yml --methods-file configs/grid/tuning_methods.yml`
root: runs/tuning
frames: 1000000
envs: [halfcheetah]
methods: [apodt, apodt_epochs5, apodt_minibatch1024, apodt_envs64, apodt_fast]
seeds: [0, 1]
results: docs/tuning
