# The fresh-seed study's methods (docs/study/PREREGISTRATION.md), frozen at registration: each is
# a full list of smile-train overrides, every setting that defines the method named, so that a
# change of a default after registration cannot change a study run (smile-grid leaves a run dir
# whose saved settings differ from these alone). Evaluation: every 100k frames and at the end,
# 20 deterministic episodes on the held-out env seeds (seed + 10000 + k).
# (smile_marl 0.2 names the critic algo.model.critic, 0.1 doi.critic: the same setting; the
# registered commit holds the file as it was run.)
ppo:            # single-agent PPO on the whole robot (Gymnasium v5 dynamics)
  overrides: [env.view=robot, doi=none, algo.model.critic=decentralized,
              algo.eval.every=100000, algo.eval.episodes=20]
mappo:          # per-joint PPO agents, centralised critic on the robot state, no graph
  overrides: [doi=none, algo.model.critic=centralized, algo.eval.every=100000, algo.eval.episodes=20]
full_central:   # the control: every joint's actor sees every joint's state; centralised critic
  overrides: [doi=full, algo.model.critic=centralized, algo.eval.every=100000, algo.eval.episodes=20]
attention:      # SMILE ATTENTION (eq. 2-3), centralised critic
  overrides: [doi=attention, algo.model.critic=centralized, doi.kwargs.local_skip=false,
              algo.eval.every=100000, algo.eval.episodes=20]
apodt:          # A-PODT as tuned on seeds 0-4 (configs/doi/apodt.yaml): attention over all
  overrides: [doi=apodt, algo.model.critic=centralized, doi.kwargs.tau=0.1,   # joints, tau 0.1,
              doi.kwargs.target=transition, doi.kwargs.support=dense,  # per-transition target
              doi.kwargs.scale=raw, doi.kwargs.top_k=auto, doi.kwargs.local_skip=false,
              algo.eval.every=100000, algo.eval.episodes=20]
apodt_paper:    # the closest reading of the paper's A-PODT (PREREGISTRATION.md, point by point):
  overrides: [doi=apodt, algo.model.critic=decentralized, doi.kwargs.tau=0.5,  # eq. 5 toward PODT's
              doi.kwargs.target=running, doi.kwargs.support=dense,     # running top-k graph
              doi.kwargs.scale=raw, doi.kwargs.top_k=auto, doi.kwargs.local_skip=false,
              algo.eval.every=100000, algo.eval.episodes=20]
