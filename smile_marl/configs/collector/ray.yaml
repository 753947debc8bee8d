# Collection on Ray workers (TorchRL's RayCollector), learning in the trainer process; PPO, A2C
# and REINFORCE. Each worker steps algo.num_envs / workers robots; docs/training.md "Collectors".
name: ray
workers: 2                # collector workers (Ray actors); algo.num_envs must be a multiple
cpus_per_worker: 1        # Ray CPUs per worker (its simulation threads)
address: null             # null: a local Ray for the run; auto or host:6379: a running cluster
