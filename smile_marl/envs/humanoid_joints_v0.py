"""# Humanoid, one agent per joint: `smile/HumanoidJoints-v0`

Gymnasium's `Humanoid-v5` split into 17 agents, one per actuated hinge joint (abdomen, hips,
knees, shoulders, elbows). A body moved by several joints (a hip's x, y and z joints) gives its
per-body features (`cinert`, `cvel`, `cfrc_ext`) to each of those agents; the torso's free joint
and the bodies no joint moves (torso, feet) form the global state.

This module defines the ParallelEnv class `HumanoidJointsEnv` (also `parallel_env`) and the AEC form `env`.

| | |
| --- | --- |
| Import | `smile_marl.make("smile/HumanoidJoints-v0")` or `pettingzoo.make("parallel", "smile/HumanoidJoints-v0")` |
| Agents | `joint_0, joint_1, joint_2, …, joint_16` (17 agents) |
| Action shape | `(1,)` per agent, float32, in the actuator's control range |
| Observation shape | `(102,)` per agent, float32 |
| State shape | `(348,)` float64, equal to `Humanoid-v5`'s observation |

## Agents

| Agent | MJCF joint | Type | Actuator | Control range | Gear |
| --- | --- | --- | --- | --- | --- |
| joint_0 | abdomen_y | hinge | abdomen_y | [-0.4, 0.4] | 100 |
| joint_1 | abdomen_z | hinge | abdomen_z | [-0.4, 0.4] | 100 |
| joint_2 | abdomen_x | hinge | abdomen_x | [-0.4, 0.4] | 100 |
| joint_3 | right_hip_x | hinge | right_hip_x | [-0.4, 0.4] | 100 |
| joint_4 | right_hip_z | hinge | right_hip_z | [-0.4, 0.4] | 100 |
| joint_5 | right_hip_y | hinge | right_hip_y | [-0.4, 0.4] | 300 |
| joint_6 | right_knee | hinge | right_knee | [-0.4, 0.4] | 200 |
| joint_7 | left_hip_x | hinge | left_hip_x | [-0.4, 0.4] | 100 |
| joint_8 | left_hip_z | hinge | left_hip_z | [-0.4, 0.4] | 100 |
| joint_9 | left_hip_y | hinge | left_hip_y | [-0.4, 0.4] | 300 |
| joint_10 | left_knee | hinge | left_knee | [-0.4, 0.4] | 200 |
| joint_11 | right_shoulder1 | hinge | right_shoulder1 | [-0.4, 0.4] | 25 |
| joint_12 | right_shoulder2 | hinge | right_shoulder2 | [-0.4, 0.4] | 25 |
| joint_13 | right_elbow | hinge | right_elbow | [-0.4, 0.4] | 25 |
| joint_14 | left_shoulder1 | hinge | left_shoulder1 | [-0.4, 0.4] | 25 |
| joint_15 | left_shoulder2 | hinge | left_shoulder2 | [-0.4, 0.4] | 25 |
| joint_16 | left_elbow | hinge | left_elbow | [-0.4, 0.4] | 25 |

## Observations

Agent `joint_i` observes `s_i ⊕ s_g`: its local state `s_i` (indices 0–24) and the global state
`s_g` (indices 25–101), all agents of equal width. `env.layout` holds the index maps
(`local_slice`, `global_slice`, `obs_index`) and `env.metadata["observation_layout"]` the same as
plain values; `env.decomposition.adjacency` is the kinematic adjacency between the agents' joints.

| Index | Part | Element |
| --- | --- | --- |
| 0 | s_i | qpos:<own joint> |
| 1 | s_i | qvel:<own joint> |
| 2 | s_i | cinert:lwaist[0] |
| 3 | s_i | cinert:lwaist[1] |
| 4 | s_i | cinert:lwaist[2] |
| 5 | s_i | cinert:lwaist[3] |
| 6 | s_i | cinert:lwaist[4] |
| 7 | s_i | cinert:lwaist[5] |
| 8 | s_i | cinert:lwaist[6] |
| 9 | s_i | cinert:lwaist[7] |
| 10 | s_i | cinert:lwaist[8] |
| 11 | s_i | cinert:lwaist[9] |
| 12 | s_i | cvel:lwaist[0] |
| 13 | s_i | cvel:lwaist[1] |
| 14 | s_i | cvel:lwaist[2] |
| 15 | s_i | cvel:lwaist[3] |
| 16 | s_i | cvel:lwaist[4] |
| 17 | s_i | cvel:lwaist[5] |
| 18 | s_i | qfrc_actuator:<own joint> |
| 19 | s_i | cfrc_ext:lwaist[0] |
| 20 | s_i | cfrc_ext:lwaist[1] |
| 21 | s_i | cfrc_ext:lwaist[2] |
| 22 | s_i | cfrc_ext:lwaist[3] |
| 23 | s_i | cfrc_ext:lwaist[4] |
| 24 | s_i | cfrc_ext:lwaist[5] |
| 25 | s_g | qpos:root[2] |
| 26 | s_g | qpos:root[3] |
| 27 | s_g | qpos:root[4] |
| 28 | s_g | qpos:root[5] |
| 29 | s_g | qpos:root[6] |
| 30 | s_g | qvel:root |
| 31 | s_g | qvel:root |
| 32 | s_g | qvel:root |
| 33 | s_g | qvel:root |
| 34 | s_g | qvel:root |
| 35 | s_g | qvel:root |
| 36 | s_g | cinert:torso[0] |
| 37 | s_g | cinert:torso[1] |
| 38 | s_g | cinert:torso[2] |
| 39 | s_g | cinert:torso[3] |
| 40 | s_g | cinert:torso[4] |
| 41 | s_g | cinert:torso[5] |
| 42 | s_g | cinert:torso[6] |
| 43 | s_g | cinert:torso[7] |
| 44 | s_g | cinert:torso[8] |
| 45 | s_g | cinert:torso[9] |
| 46 | s_g | cinert:right_foot[0] |
| 47 | s_g | cinert:right_foot[1] |
| 48 | s_g | cinert:right_foot[2] |
| 49 | s_g | cinert:right_foot[3] |
| 50 | s_g | cinert:right_foot[4] |
| 51 | s_g | cinert:right_foot[5] |
| 52 | s_g | cinert:right_foot[6] |
| 53 | s_g | cinert:right_foot[7] |
| 54 | s_g | cinert:right_foot[8] |
| 55 | s_g | cinert:right_foot[9] |
| 56 | s_g | cinert:left_foot[0] |
| 57 | s_g | cinert:left_foot[1] |
| 58 | s_g | cinert:left_foot[2] |
| 59 | s_g | cinert:left_foot[3] |
| 60 | s_g | cinert:left_foot[4] |
| 61 | s_g | cinert:left_foot[5] |
| 62 | s_g | cinert:left_foot[6] |
| 63 | s_g | cinert:left_foot[7] |
| 64 | s_g | cinert:left_foot[8] |
| 65 | s_g | cinert:left_foot[9] |
| 66 | s_g | cvel:torso[0] |
| 67 | s_g | cvel:torso[1] |
| 68 | s_g | cvel:torso[2] |
| 69 | s_g | cvel:torso[3] |
| 70 | s_g | cvel:torso[4] |
| 71 | s_g | cvel:torso[5] |
| 72 | s_g | cvel:right_foot[0] |
| 73 | s_g | cvel:right_foot[1] |
| 74 | s_g | cvel:right_foot[2] |
| 75 | s_g | cvel:right_foot[3] |
| 76 | s_g | cvel:right_foot[4] |
| 77 | s_g | cvel:right_foot[5] |
| 78 | s_g | cvel:left_foot[0] |
| 79 | s_g | cvel:left_foot[1] |
| 80 | s_g | cvel:left_foot[2] |
| 81 | s_g | cvel:left_foot[3] |
| 82 | s_g | cvel:left_foot[4] |
| 83 | s_g | cvel:left_foot[5] |
| 84 | s_g | cfrc_ext:torso[0] |
| 85 | s_g | cfrc_ext:torso[1] |
| 86 | s_g | cfrc_ext:torso[2] |
| 87 | s_g | cfrc_ext:torso[3] |
| 88 | s_g | cfrc_ext:torso[4] |
| 89 | s_g | cfrc_ext:torso[5] |
| 90 | s_g | cfrc_ext:right_foot[0] |
| 91 | s_g | cfrc_ext:right_foot[1] |
| 92 | s_g | cfrc_ext:right_foot[2] |
| 93 | s_g | cfrc_ext:right_foot[3] |
| 94 | s_g | cfrc_ext:right_foot[4] |
| 95 | s_g | cfrc_ext:right_foot[5] |
| 96 | s_g | cfrc_ext:left_foot[0] |
| 97 | s_g | cfrc_ext:left_foot[1] |
| 98 | s_g | cfrc_ext:left_foot[2] |
| 99 | s_g | cfrc_ext:left_foot[3] |
| 100 | s_g | cfrc_ext:left_foot[4] |
| 101 | s_g | cfrc_ext:left_foot[5] |

`state()` returns the single-robot observation (`state_space`), equal to Gymnasium's.

## Actions

Each agent sets the control of its joint's actuator: a float32 array of shape `(1,)`. Values outside
the control range are clipped to it (the control cost uses the clipped value; identical to Gymnasium
for in-range actions). A missing or unknown agent, a wrong shape or dtype, or a NaN/Inf raises a
ValueError naming the agent, before the simulation moves.

## Rewards

`reward = forward_reward_weight * x_velocity + healthy_reward * is_healthy - ctrl_cost_weight * Σ_i ctrl_i²
- clip(contact_cost_weight * Σ cfrc_ext², contact_cost_range)`, the same for every agent, where
`x_velocity` is the centre of mass's. Infos: `reward_survive`, `reward_forward`, `reward_ctrl`,
`reward_contact`, `x_position`, `y_position`, `tendon_length`, `tendon_velocity`,
`distance_from_origin`, `x_velocity`, `y_velocity`, `unstable`.

## Starting state

`qpos = qpos0 + U(±reset_noise_scale)`, `qvel = U(±reset_noise_scale)`, as `Humanoid-v5`.

## Episode end

Every agent terminates when the torso height leaves `healthy_z_range` (open interval; if
`terminate_when_unhealthy`). Truncated after `max_cycles` steps. A simulation that diverges (MuJoCo reports a bad `qpos`/`qvel`/`qacc`, or the state is not
finite) truncates every agent with `infos[agent]["unstable"] = True`, reward 0 and a finite
observation. Stepping after the episode ended raises a RuntimeError.

## Arguments

| Argument | Default | Meaning |
| --- | --- | --- |
| `max_cycles` | `1000` | steps after which every agent is truncated (Gymnasium's TimeLimit) |
| `render_mode` | `None` | `"rgb_array"` or `"depth_array"` (headless with `MUJOCO_GL=egl`), or `"human"` with a display |
| `width`, `height` | `480` | rendered image size |
| `camera_id`, `camera_name` | `None` | camera to render from (default: Gymnasium's camera for this robot) |
| `per_agent_ctrl_cost` | `False` | if True, each agent pays only its own control cost (deviates from Gymnasium) |
| `state_dtype` | `"float64"` | `state()`'s dtype: `"float64"` (Gymnasium's observation, bit for bit) or `"float32"` (what a centralised critic in TorchRL or BenchMARL takes without `DoubleToFloat`) |
| `obs_k` | `0` | observation depth (MaMuJoCo's `agent_obsk`): `s_i` also holds the local states of the joints within `obs_k` hops of agent `i`'s in the kinematic adjacency, nearest first, zero-padded at the end to equal widths (`env.layout.neighbours`, `env.layout.pad_mask`) |
| `partition` | `"joints"` | one agent per actuated joint (`joint_<i>`); or a MaMuJoCo factorization of this robot (`"2x3"`, ...) or a list of groups of actuator or joint names: one agent per group (`agent_<g>`), acting on its actuators in order (actions as wide as the largest group, the rest padding: `env.partition.pad_mask`) and observing its joints' local states (`smile_marl.envs.partitions`) |

Gymnasium v5 arguments of this robot, with Gymnasium's defaults:

| Argument | Default |
| --- | --- |
| `xml_file` | `'humanoid.xml'` |
| `frame_skip` | `5` |
| `forward_reward_weight` | `1.25` |
| `ctrl_cost_weight` | `0.1` |
| `contact_cost_weight` | `5e-07` |
| `contact_cost_range` | `(-inf, 10.0)` |
| `healthy_reward` | `5.0` |
| `terminate_when_unhealthy` | `True` |
| `healthy_z_range` | `(1.0, 2.0)` |
| `reset_noise_scale` | `0.01` |
| `exclude_current_positions_from_observation` | `True` |
| `include_cinert_in_observation` | `True` |
| `include_cvel_in_observation` | `True` |
| `include_qfrc_actuator_in_observation` | `True` |
| `include_cfrc_ext_in_observation` | `True` |

## Version history

* v0: initial release (smile_marl 0.1.0), physics and reward identical to Gymnasium `Humanoid-v5`.
"""

from __future__ import annotations

from smile_marl.envs._aec import aec_constructor
from smile_marl.envs.joints_env import JointsEnv
from smile_marl.envs.robots import Humanoid

__all__ = ["HumanoidJointsEnv", "env", "parallel_env"]


class HumanoidJointsEnv(JointsEnv):
    __doc__ = __doc__
    robot_cls = Humanoid
    env_id = "smile/HumanoidJoints-v0"


parallel_env = HumanoidJointsEnv
env = aec_constructor(HumanoidJointsEnv)
