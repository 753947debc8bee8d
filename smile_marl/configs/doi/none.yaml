# Independent agents (IPPO): each joint sees its own state and the root's.
method: none
kwargs: {}
