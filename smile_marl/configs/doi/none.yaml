# Independent agents (IPPO): each joint sees its own state and the root's.
method: none
critic: decentralized     # decentralized: a value per agent on ŝ_i; centralized: on `state` (MAPPO)
kwargs: {}
