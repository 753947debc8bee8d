# The first tuning run was made with A-PODT's first defaults: the sparse support
# (support=podt), tau = 0.5 and the decentralised critic, pinned here so that the file still
# describes those runs.
# Variants of smile-train's defaults for the tuning run (configs/grid/tuning.yml).
apodt:                # the defaults: 16 robots, 4096 frames/batch, 10 epochs, minibatch 512
  overrides: [doi=apodt, doi.kwargs.support=podt, doi.kwargs.tau=0.5, algo.model.critic=decentralized]
apodt_epochs5:        # half the update: 5 epochs
  overrides: [doi=apodt, doi.kwargs.support=podt, doi.kwargs.tau=0.5, algo.model.critic=decentralized,
              algo.epochs=5]
apodt_minibatch1024:  # half the optimiser steps: minibatch 1024
  overrides: [doi=apodt, doi.kwargs.support=podt, doi.kwargs.tau=0.5, algo.model.critic=decentralized,
              algo.minibatch_size=1024]
apodt_envs64:         # cheaper collection: 64 robots per call (64 steps each per batch)
  overrides: [doi=apodt, doi.kwargs.support=podt, doi.kwargs.tau=0.5, algo.model.critic=decentralized,
              algo.num_envs=64]
apodt_fast:           # all three
  overrides: [doi=apodt, doi.kwargs.support=podt, doi.kwargs.tau=0.5, algo.model.critic=decentralized,
              algo.num_envs=64, algo.epochs=5, algo.minibatch_size=1024]
