"""# Ant, one agent per joint: `smile/AntJoints-v0`

Gymnasium's `Ant-v5` (a quadruped: torso and four legs of hip and ankle) split into 8 agents, one
per actuated hinge joint, in the XML's actuator order (hip_4, ankle_4, hip_1, …). Each agent's local
state holds its joint's position and velocity and the (clipped) external contact force of the body
its joint moves; the torso's free joint and the forces on the torso and the welded upper legs form
the global state.

This module defines the ParallelEnv class `AntJointsEnv` (also `parallel_env`) and the AEC form `env`.

| | |
| --- | --- |
| Import | `smile_marl.make("smile/AntJoints-v0")` or `pettingzoo.make("parallel", "smile/AntJoints-v0")` |
| Agents | `joint_0, joint_1, joint_2, …, joint_7` (8 agents) |
| Action shape | `(1,)` per agent, float32, in the actuator's control range |
| Observation shape | `(49,)` per agent, float32 |
| State shape | `(105,)` float64, equal to `Ant-v5`'s observation |

## Agents

| Agent | MJCF joint | Type | Actuator | Control range | Gear |
| --- | --- | --- | --- | --- | --- |
| joint_0 | hip_4 | hinge | (unnamed #0) | [-1, 1] | 150 |
| joint_1 | ankle_4 | hinge | (unnamed #1) | [-1, 1] | 150 |
| joint_2 | hip_1 | hinge | (unnamed #2) | [-1, 1] | 150 |
| joint_3 | ankle_1 | hinge | (unnamed #3) | [-1, 1] | 150 |
| joint_4 | hip_2 | hinge | (unnamed #4) | [-1, 1] | 150 |
| joint_5 | ankle_2 | hinge | (unnamed #5) | [-1, 1] | 150 |
| joint_6 | hip_3 | hinge | (unnamed #6) | [-1, 1] | 150 |
| joint_7 | ankle_3 | hinge | (unnamed #7) | [-1, 1] | 150 |

## Observations

Agent `joint_i` observes `s_i ⊕ s_g`: its local state `s_i` (indices 0–7) and the global state
`s_g` (indices 8–48), all agents of equal width. `env.layout` holds the index maps
(`local_slice`, `global_slice`, `obs_index`) and `env.metadata["observation_layout"]` the same as
plain values; `env.decomposition.adjacency` is the kinematic adjacency between the agents' joints.

| Index | Part | Element |
| --- | --- | --- |
| 0 | s_i | qpos:<own joint> |
| 1 | s_i | qvel:<own joint> |
| 2 | s_i | cfrc_ext:aux_4[0] |
| 3 | s_i | cfrc_ext:aux_4[1] |
| 4 | s_i | cfrc_ext:aux_4[2] |
| 5 | s_i | cfrc_ext:aux_4[3] |
| 6 | s_i | cfrc_ext:aux_4[4] |
| 7 | s_i | cfrc_ext:aux_4[5] |
| 8 | s_g | qpos:root[2] |
| 9 | s_g | qpos:root[3] |
| 10 | s_g | qpos:root[4] |
| 11 | s_g | qpos:root[5] |
| 12 | s_g | qpos:root[6] |
| 13 | s_g | qvel:root |
| 14 | s_g | qvel:root |
| 15 | s_g | qvel:root |
| 16 | s_g | qvel:root |
| 17 | s_g | qvel:root |
| 18 | s_g | qvel:root |
| 19 | s_g | cfrc_ext:torso[0] |
| 20 | s_g | cfrc_ext:torso[1] |
| 21 | s_g | cfrc_ext:torso[2] |
| 22 | s_g | cfrc_ext:torso[3] |
| 23 | s_g | cfrc_ext:torso[4] |
| 24 | s_g | cfrc_ext:torso[5] |
| 25 | s_g | cfrc_ext:front_left_leg[0] |
| 26 | s_g | cfrc_ext:front_left_leg[1] |
| 27 | s_g | cfrc_ext:front_left_leg[2] |
| 28 | s_g | cfrc_ext:front_left_leg[3] |
| 29 | s_g | cfrc_ext:front_left_leg[4] |
| 30 | s_g | cfrc_ext:front_left_leg[5] |
| 31 | s_g | cfrc_ext:front_right_leg[0] |
| 32 | s_g | cfrc_ext:front_right_leg[1] |
| 33 | s_g | cfrc_ext:front_right_leg[2] |
| 34 | s_g | cfrc_ext:front_right_leg[3] |
| 35 | s_g | cfrc_ext:front_right_leg[4] |
| 36 | s_g | cfrc_ext:front_right_leg[5] |
| 37 | s_g | cfrc_ext:back_leg[0] |
| 38 | s_g | cfrc_ext:back_leg[1] |
| 39 | s_g | cfrc_ext:back_leg[2] |
| 40 | s_g | cfrc_ext:back_leg[3] |
| 41 | s_g | cfrc_ext:back_leg[4] |
| 42 | s_g | cfrc_ext:back_leg[5] |
| 43 | s_g | cfrc_ext:right_back_leg[0] |
| 44 | s_g | cfrc_ext:right_back_leg[1] |
| 45 | s_g | cfrc_ext:right_back_leg[2] |
| 46 | s_g | cfrc_ext:right_back_leg[3] |
| 47 | s_g | cfrc_ext:right_back_leg[4] |
| 48 | s_g | cfrc_ext:right_back_leg[5] |

`state()` returns the single-robot observation (`state_space`), equal to Gymnasium's.

## Actions

Each agent sets the control of its joint's actuator: a float32 array of shape `(1,)`. Values outside
the control range are clipped to it (the control cost uses the clipped value; identical to Gymnasium
for in-range actions). A missing or unknown agent, a wrong shape or dtype, or a NaN/Inf raises a
ValueError naming the agent, before the simulation moves.

## Rewards

`reward = forward_reward_weight * x_velocity + healthy_reward * is_healthy - ctrl_cost_weight * Σ_i a_i²
- contact_cost_weight * Σ clip(cfrc_ext, contact_force_range)²`, the same for every agent, where
`x_velocity` is the main body's. Infos: `reward_forward`, `reward_ctrl`, `reward_contact`,
`reward_survive`, `x_position`, `y_position`, `distance_from_origin`, `x_velocity`, `y_velocity`,
`unstable`.

## Starting state

`qpos = qpos0 + U(±reset_noise_scale)`, `qvel = reset_noise_scale * N(0, 1)`, as `Ant-v5`.

## Episode end

Every agent terminates when the state is not finite or the torso height leaves `healthy_z_range`
(closed interval; if `terminate_when_unhealthy`). Truncated after `max_cycles` steps. A simulation that diverges (MuJoCo reports a bad `qpos`/`qvel`/`qacc`, or the state is not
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
| `xml_file` | `'ant.xml'` |
| `frame_skip` | `5` |
| `forward_reward_weight` | `1.0` |
| `ctrl_cost_weight` | `0.5` |
| `contact_cost_weight` | `0.0005` |
| `healthy_reward` | `1.0` |
| `main_body` | `1` |
| `terminate_when_unhealthy` | `True` |
| `healthy_z_range` | `(0.2, 1.0)` |
| `contact_force_range` | `(-1.0, 1.0)` |
| `reset_noise_scale` | `0.1` |
| `exclude_current_positions_from_observation` | `True` |
| `include_cfrc_ext_in_observation` | `True` |

## Version history

* v0: initial release (smile_marl 0.1.0), physics and reward identical to Gymnasium `Ant-v5`.
"""

from __future__ import annotations

from smile_marl.envs._aec import aec_constructor
from smile_marl.envs.joints_env import JointsEnv
from smile_marl.envs.robots import Ant

__all__ = ["AntJointsEnv", "env", "parallel_env"]


class AntJointsEnv(JointsEnv):
    __doc__ = __doc__
    robot_cls = Ant
    env_id = "smile/AntJoints-v0"


parallel_env = AntJointsEnv
env = aec_constructor(AntJointsEnv)
