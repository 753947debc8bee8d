backend: tensorboard      # event files in <run_dir>/tensorboard
