backend: wandb
mode: offline             # no account or network needed; WANDB_MODE=online syncs as usual
project: smile_marl
