"""# HalfCheetah, one agent per joint: `smile/HalfCheetahJoints-v0`

Gymnasium's `HalfCheetah-v5` (a planar cat-like runner: torso, back and front legs with
thigh, shin and foot) split into 6 agents, one per actuated hinge joint. The torso's root joints
(`rootx`, `rootz`, `rooty`) are not actuated: they form the global state.

This module defines the ParallelEnv class `HalfCheetahJointsEnv` (also `parallel_env`) and the AEC form `env`.

| | |
| --- | --- |
| Import | `smile_marl.make("smile/HalfCheetahJoints-v0")` or `pettingzoo.make("parallel", "smile/HalfCheetahJoints-v0")` |
| Agents | `joint_0, joint_1, joint_2, …, joint_5` (6 agents) |
| Action shape | `(1,)` per agent, float32, in the actuator's control range |
| Observation shape | `(7,)` per agent, float32 |
| State shape | `(17,)` float64, equal to `HalfCheetah-v5`'s observation |

## Agents

| Agent | MJCF joint | Type | Actuator | Control range | Gear |
| --- | --- | --- | --- | --- | --- |
| joint_0 | bthigh | hinge | bthigh | [-1, 1] | 120 |
| joint_1 | bshin | hinge | bshin | [-1, 1] | 90 |
| joint_2 | bfoot | hinge | bfoot | [-1, 1] | 60 |
| joint_3 | fthigh | hinge | fthigh | [-1, 1] | 120 |
| joint_4 | fshin | hinge | fshin | [-1, 1] | 60 |
| joint_5 | ffoot | hinge | ffoot | [-1, 1] | 30 |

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

`reward = forward_reward_weight * x_velocity - ctrl_cost_weight * Σ_i a_i²`, the same for every
agent (`x_velocity` is the torso's x displacement over one step divided by `dt = 0.05`). Infos carry
`reward_forward` and `reward_ctrl` (summing to the reward), `x_position`, `x_velocity` and
`unstable`, with the same keys at reset (terms 0 there).

## Starting state

`qpos = qpos0 + U(-reset_noise_scale, reset_noise_scale)`, `qvel = reset_noise_scale * N(0, 1)`,
drawn from `np_random` in Gymnasium's order: `reset(seed=s)` equals `HalfCheetah-v5`'s `reset(seed=s)`.

## Episode end

Never terminates. Every agent is truncated after `max_cycles` steps (1000). A simulation that diverges (MuJoCo reports a bad `qpos`/`qvel`/`qacc`, or the state is not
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
| `xml_file` | `'half_cheetah.xml'` |
| `frame_skip` | `5` |
| `forward_reward_weight` | `1.0` |
| `ctrl_cost_weight` | `0.1` |
| `reset_noise_scale` | `0.1` |
| `exclude_current_positions_from_observation` | `True` |

## Version history

* v0: initial release (smile_marl 0.1.0), physics and reward identical to Gymnasium `HalfCheetah-v5`.
"""

from __future__ import annotations

from smile_marl.envs._aec import aec_constructor
from smile_marl.envs.joints_env import JointsEnv
from smile_marl.envs.robots import HalfCheetah

__all__ = ["HalfCheetahJointsEnv", "env", "parallel_env"]


class HalfCheetahJointsEnv(JointsEnv):
    __doc__ = __doc__
    robot_cls = HalfCheetah
    env_id = "smile/HalfCheetahJoints-v0"


parallel_env = HalfCheetahJointsEnv
env = aec_constructor(HalfCheetahJointsEnv)
