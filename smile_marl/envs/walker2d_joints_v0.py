"""# Walker2d, one agent per joint: `smile/Walker2dJoints-v0`

Gymnasium's `Walker2d-v5` (a planar biped: torso and two legs of thigh, leg, foot) split into 6
agents, one per actuated hinge joint. The root joints form the global state. Velocities in the
observation are clipped to ±10, as in Gymnasium.

This module defines the ParallelEnv class `Walker2dJointsEnv` (also `parallel_env`) and the AEC form `env`.

| | |
| --- | --- |
| Import | `smile_marl.make("smile/Walker2dJoints-v0")` or `pettingzoo.make("parallel", "smile/Walker2dJoints-v0")` |
| Agents | `joint_0, joint_1, joint_2, …, joint_5` (6 agents) |
| Action shape | `(1,)` per agent, float32, in the actuator's control range |
| Observation shape | `(7,)` per agent, float32 |
| State shape | `(17,)` float64, equal to `Walker2d-v5`'s observation |

## Agents

| Agent | MJCF joint | Type | Actuator | Control range | Gear |
| --- | --- | --- | --- | --- | --- |
| joint_0 | thigh_joint | hinge | (unnamed #0) | [-1, 1] | 100 |
| joint_1 | leg_joint | hinge | (unnamed #1) | [-1, 1] | 100 |
| joint_2 | foot_joint | hinge | (unnamed #2) | [-1, 1] | 100 |
| joint_3 | thigh_left_joint | hinge | (unnamed #3) | [-1, 1] | 100 |
| joint_4 | leg_left_joint | hinge | (unnamed #4) | [-1, 1] | 100 |
| joint_5 | foot_left_joint | hinge | (unnamed #5) | [-1, 1] | 100 |

## Observations

Agent `joint_i` observes `s_i ⊕ s_g`: its local state `s_i` (indices 0–1) and the global state
`s_g` (indices 2–6), all agents of equal width. `env.layout` holds the index maps
(`local_slice`, `global_slice`, `obs_index`) and `env.metadata["observation_layout"]` the same as
plain values; `env.decomposition.adjacency` is the kinematic adjacency between the agents' joints.

| Index | Part | Element |
| --- | --- | --- |
| 0 | s_i | qpos:<own joint> |
| 1 | s_i | qvel:<own joint> |
| 2 | s_g | qpos:rootz |
| 3 | s_g | qpos:rooty |
| 4 | s_g | qvel:rootx |
| 5 | s_g | qvel:rootz |
| 6 | s_g | qvel:rooty |

`state()` returns the single-robot observation (`state_space`), equal to Gymnasium's.

## Actions

Each agent sets the control of its joint's actuator: a float32 array of shape `(1,)`. Values outside
the control range are clipped to it (the control cost uses the clipped value; identical to Gymnasium
for in-range actions). A missing or unknown agent, a wrong shape or dtype, or a NaN/Inf raises a
ValueError naming the agent, before the simulation moves.

## Rewards

`reward = forward_reward_weight * x_velocity + healthy_reward * is_healthy - ctrl_cost_weight * Σ_i a_i²`,
the same for every agent. Infos: `reward_forward`, `reward_ctrl`, `reward_survive`, `x_position`,
`z_distance_from_origin`, `x_velocity`, `unstable`.

## Starting state

`qpos = qpos0 + U(±reset_noise_scale)`, `qvel = U(±reset_noise_scale)`, as `Walker2d-v5`.

## Episode end

Every agent terminates when the torso height leaves `healthy_z_range` or its angle leaves
`healthy_angle_range` (if `terminate_when_unhealthy`). Truncated after `max_cycles` steps. A simulation that diverges (MuJoCo reports a bad `qpos`/`qvel`/`qacc`, or the state is not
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
| `xml_file` | `'walker2d_v5.xml'` |
| `frame_skip` | `4` |
| `forward_reward_weight` | `1.0` |
| `ctrl_cost_weight` | `0.001` |
| `healthy_reward` | `1.0` |
| `terminate_when_unhealthy` | `True` |
| `healthy_z_range` | `(0.8, 2.0)` |
| `healthy_angle_range` | `(-1.0, 1.0)` |
| `reset_noise_scale` | `0.005` |
| `exclude_current_positions_from_observation` | `True` |

## Version history

* v0: initial release (smile_marl 0.1.0), physics and reward identical to Gymnasium `Walker2d-v5`.
"""

from __future__ import annotations

from smile_marl.envs._aec import aec_constructor
from smile_marl.envs.joints_env import JointsEnv
from smile_marl.envs.robots import Walker2d

__all__ = ["Walker2dJointsEnv", "env", "parallel_env"]


class Walker2dJointsEnv(JointsEnv):
    __doc__ = __doc__
    robot_cls = Walker2d
    env_id = "smile/Walker2dJoints-v0"


parallel_env = Walker2dJointsEnv
env = aec_constructor(Walker2dJointsEnv)
