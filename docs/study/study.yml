# The first registered study's design and analysis (PREREGISTRATION.md), in the form the study
# tool reads (smile_marl/study/spec.py documents every key):
#   python -m smile_marl.study report --out docs/study
# Written after the runs, from the constants the registered commit's smile_marl/study/analysis.py
# and report.py held (the numbers PREREGISTRATION.md states): the same analysis, now data; the
# report regenerates byte for byte from it. A new study writes this file before its runs.
folder: docs/study  # where the study lives (the report's commands name it)
title: The fresh-seed study of SMILE against its controls
frames: 1000000  # each run's budget (245 iterations of 4096 frames: 1,003,520)
first_seed: 100  # seeds 100.. were never used for any choice in this project
robots:  # report order; random_return: python -m smile_marl.study.random_returns (seed 100)
  halfcheetah: {env: smile/HalfCheetahJoints-v0, joints: 6, random_return: -321.43, seeds: 10}
  walker2d: {env: smile/Walker2dJoints-v0, joints: 6, random_return: 2.10, seeds: 5}
  hopper: {env: smile/HopperJoints-v0, joints: 3, random_return: 17.59, seeds: 5}
  swimmer: {env: smile/SwimmerJoints-v0, joints: 2, random_return: 0.96, seeds: 5,
            skip: [full_central, attention]}
  ant: {env: smile/AntJoints-v0, joints: 8, random_return: -62.38, seeds: 5,
        skip: [attention, apodt_paper]}
methods: [ppo, mappo, full_central, attention, apodt, apodt_paper]  # configs/grid/study_methods.yml
graph_methods: [attention, apodt, apodt_paper]  # learned graphs: their DoI diagnostics
reference: ppo  # normalised score 1: the median final return of the robot's ppo runs
min_seeds: 5  # fewer seeds in a cell: points, no interval
resamples: 10000  # stratified bootstrap, percentile intervals
hypotheses:
  H1:
    statement: "`apodt` > `mappo` (the graph helps over per-joint PPO with the same critic)"
    test: improvement
    a: apodt
    b: mappo
  H2:
    statement: "`apodt` is not worse than `ppo` by more than 0.10 normalised"
    test: non_inferiority
    a: apodt
    b: ppo
    margin: 0.10
  H3:
    statement: "`apodt` > `full_central` (the learned graph beats showing every joint everything)"
    test: improvement
    a: apodt
    b: full_central
    robots: [halfcheetah, walker2d, hopper, ant]
  H4:
    statement: "the learned graph is not uniform and depends on the posture (HalfCheetah)"
    test: graph
    method: apodt
    robots: [halfcheetah, walker2d, hopper, ant]  # the first is the primary
    entropy_bound: 0.95
    mi_floor: 0.01
  H5:
    statement: "the advantage over `ppo` grows with the number of joints"
    test: slope
    a: apodt
    b: ppo
    secondary: [mappo]
pairs: [[apodt, mappo], [apodt, full_central], [apodt, ppo], [apodt_paper, ppo]]
notes:
  pooling: "each run weighs the same, so HalfCheetah's 10 seeds weigh twice another robot's 5"
  graphs: >-
    Per run, on its final policy's 20 held-out evaluation episodes: ρ, the mean over steps and
    joints of a DoI row's entropy over log n (1: uniform); the excess MI, I(posture; the joint
    each joint attends to most) minus its mean under 200 circular shifts of the posture
    sequence, and the fraction of shifts at least as large (the permutation p). Means over the
    analysable seeds with 95% bootstrap intervals; the verdict by H4's rule (ρ < 0.95 and excess
    MI > 0). H4's test is HalfCheetah's `apodt`; the others are reported alike.
  cost: >-
    Median milliseconds of an iteration's update (10 epochs of 8 minibatches of 512 frames), two
    runs side by side on one 2-core machine:
reproduction:  # PREREGISTRATION.md, Amendment 1: the first registration's exports, rerun
  runs: first_registration/runs
  commit: 4c6bf61
