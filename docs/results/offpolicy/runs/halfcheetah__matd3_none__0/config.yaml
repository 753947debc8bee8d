env:
  name: halfcheetah
  id: smile/HalfCheetahJoints-v0
  gamma: 0.99
  max_cycles: 1000
  view: joints
  partition: joints
  kwargs: {}
algo:
  loss: matd3
  eval:
    episodes: 10
    every: 30000
  checkpoint_every: 10
  matd3:
    share_params: false
    predictor_lr: 0.001
    graph_every: 1000
    graph_batch: 4096
    num_envs: 1
    buffer_size: 1000000
    batch_size: 256
    learning_starts: 25000
    updates_per_frame: 1
    actor_lr: 0.0003
    critic_lr: 0.0003
    polyak_tau: 0.005
    hidden:
    - 256
    - 256
    log_every: 5000
    exploration_noise: 0.1
    policy_noise: 0.2
    noise_clip: 0.5
    policy_frequency: 2
doi:
  method: none
  kwargs: {}
logger:
  backend: csv
collector:
  name: local
total_frames: 300000
seed: 0
device: auto
threads: 1
run_dir: runs/offpolicy/halfcheetah__matd3_none__0
resume: false
overwrite: false
progress: false
plugins: []
