# smile-train: multi-agent PPO on a joint-agent robot with a coordination graph.
# Stable top-level keys; everything else lives in the groups below (see docs/training.md).
defaults:
  - env: halfcheetah      # halfcheetah hopper walker2d swimmer ant humanoid many_swimmer
  - algo: ppo             # collector, loss, optimiser, model (critic included), evaluation
  - doi: apodt            # none full physical attention podt apodt
  - optional doi_algo: ${doi}_${algo}  # what a DoI method sets in a rule's group (apodt_ppo: its critic)
  - logger: csv           # wandb tensorboard csv none (metrics.csv is always written)
  - collector: local      # local | ray (collection on Ray workers: PPO, A2C, REINFORCE)
  - override hydra/job_logging: disabled    # no train.log in the working folder
  - override hydra/hydra_logging: disabled
  - _self_

total_frames: 300000      # environment steps (robots x steps); its time on 2 cores: docs/benchmarks.md
seed: 0
device: auto              # auto | cpu | cuda: where updates run; collection stays on CPU
threads: auto             # torch and simulation threads: auto = all cores; 1 per run in parallel grids
run_dir: null             # null: runs/<env>__<doi>__<seed>__<time>
resume: false             # continue the run in run_dir (same settings; total_frames may grow)
overwrite: false          # a fresh run into a used run_dir: move its files to run_dir/replaced/<time>/
progress: true            # the progress bar on stderr
plugins: []               # your DoI methods / learning rules: modules or .py files (smile_marl.plugins)

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
