# Methods of the comparison grid (smile-grid): each is a list of smile-train overrides, plus
# optional per-robot overrides (the once-tuned settings). Add your own method here, or pass
# another file with `smile-grid --methods-file`. The probes pin every A-PODT setting they were run
# with, so that they keep describing their published runs when the defaults change.
ppo:        # single-agent PPO on the whole robot (Gymnasium v5 dynamics)
  overrides: [env.view=robot, doi=none]
a2c:        # the paper's actor-critic ("AC"), TorchRL's A2CLoss
  overrides: [env.view=robot, doi=none, algo=a2c]
  per_env:    # each robot's best learning rate in the baselines' tuning run (docs/tuning/baselines)
    halfcheetah: [algo.lr=6.0e-3]
    hopper: [algo.lr=2.0e-3]
    walker2d: [algo.lr=2.0e-3]
    swimmer: [algo.lr=8.0e-5]   # the sweep extended once more on Swimmer
reinforce:  # REINFORCE with a value baseline, TorchRL's ReinforceLoss
  overrides: [env.view=robot, doi=none, algo=reinforce]
  per_env:    # the tuning run's best where it was not the default's 1e-3
    halfcheetah: [algo.lr=3.0e-3]
    swimmer: [algo.lr=3.0e-4]
ippo:       # one PPO agent per joint, no coordination
  overrides: [doi=none]
mappo:      # one PPO agent per joint, centralised critic on the robot state
  overrides: [doi=none, algo.model.critic=centralized]
attention:  # SMILE: dense attention graph
  overrides: [doi=attention]
  per_env:    # MAPPO's centralised critic where it won on seeds 0-1 (the critic probes, docs/tuning)
    halfcheetah: [algo.model.critic=centralized]
    walker2d: [algo.model.critic=centralized]
    swimmer: [algo.model.critic=centralized]
podt:       # SMILE: prediction-error graph
  overrides: [doi=podt]
  per_env:    # MAPPO's centralised critic where it won on seeds 0-1 (the critic probes, docs/tuning)
    hopper: [algo.model.critic=centralized]
    walker2d: [algo.model.critic=centralized]
attention_decentral:  # ATTENTION with each agent's critic on its ŝ_i, on every robot (the default
  overrides: [doi=attention, algo.model.critic=decentralized]  # before the critic probes)
podt_decentral:       # PODT with each agent's critic on its ŝ_i, on every robot (the default
  overrides: [doi=podt, algo.model.critic=decentralized]       # before the critic probes)
apodt:      # SMILE: attention pulled toward the PODT graph (configs/doi/apodt.yaml: all joints,
  overrides: [doi=apodt]  # tau = 0.1 and MAPPO's centralised critic)
apodt_decentral:  # A-PODT's default after the graph probe: with a decentralised critic on each ŝ_i
  overrides: [doi=apodt, doi.kwargs.support=dense, doi.kwargs.tau=0.1, algo.model.critic=decentralized]
apodt_sparse:  # A-PODT's first default: attention over the PODT links only, tau = 0.5
  overrides: [doi=apodt, doi.kwargs.support=podt, doi.kwargs.tau=0.5, algo.model.critic=decentralized]
cem:        # the cross-entropy method on a linear policy; 64 candidates per generation won on
  overrides: [env.view=robot, doi=none, algo=cem, algo.cem.population=64]  # every robot (tuning)
ddpg:       # DDPG, one update per frame (TorchRL's DDPGLoss)
  overrides: [env.view=robot, doi=none, algo=ddpg]
attention_central:  # ATTENTION with MAPPO's centralised critic, as A-PODT has it, on
  overrides: [doi=attention, algo.model.critic=centralized]  # every robot (the critic probes)
podt_central:       # PODT with MAPPO's centralised critic, as A-PODT has it, on
  overrides: [doi=podt, algo.model.critic=centralized]       # every robot (the critic probes)
apodt_central:  # A-PODT with MAPPO's centralised critic on the robot state (the actors unchanged)
  overrides: [doi=apodt, doi.kwargs.support=podt, doi.kwargs.tau=0.5, algo.model.critic=centralized]
apodt_skip_central:  # A-PODT, ŝ_i also holding the raw s_i, and the centralised critic
  overrides: [doi=apodt, doi.kwargs.support=podt, doi.kwargs.tau=0.5, doi.kwargs.local_skip=true,
              algo.model.critic=centralized]
apodt_dense:  # A-PODT attending over all joints (eq. 2 as written), like ATTENTION, τ = 0.5
  overrides: [doi=apodt, doi.kwargs.support=dense, doi.kwargs.tau=0.5, algo.model.critic=decentralized]
apodt_dense_tau01:  # the same, weaker pull: the graph probe's winner (runs relabelled apodt_decentral)
  overrides: [doi=apodt, doi.kwargs.support=dense, doi.kwargs.tau=0.1, algo.model.critic=decentralized]
apodt_dense_running:  # dense A-PODT pulled toward PODT's running top-k graph (the paper's W_p)
  overrides: [doi=apodt, doi.kwargs.support=dense, doi.kwargs.tau=0.5, doi.kwargs.target=running,
              algo.model.critic=decentralized]
apodt_dense_matched:  # apodt_dense_tau01 with eq. 5's alignment gradient at the policy's norm
  overrides: [doi=apodt, doi.kwargs.support=dense, doi.kwargs.tau=0.1, doi.kwargs.scale=matched,
              algo.model.critic=decentralized]
apodt_dense_central_epochs5:  # A-PODT's default after the critic probe, 5 PPO epochs per batch, not 10
  overrides: [doi=apodt, doi.kwargs.support=dense, doi.kwargs.tau=0.1, algo.model.critic=centralized,
              algo.epochs=5]
apodt_lean:  # A-PODT's default, cheaper: attention MLPs 16 wide (features 8), minibatch 1024
  overrides: [doi=apodt, doi.kwargs.support=dense, doi.kwargs.tau=0.1, algo.model.critic=centralized,
              "doi.kwargs.hidden=[16]", doi.kwargs.feature_dim=8, algo.minibatch_size=1024]
