"""# Swimmer, one agent per joint: `smile/SwimmerJoints-v0`

Gymnasium's `Swimmer-v5` (three capsules in a viscous fluid) split into 2 agents, one per
actuated hinge joint. The free planar root (`slider1`, `slider2`, `free_body_rot`) forms the global
state. Note: PPO on Swimmer needs γ close to 1 (≈0.9999) to learn to swim.

This module defines the ParallelEnv class `SwimmerJointsEnv` (also `parallel_env`) and the AEC form `env`.

| | |
| --- | --- |
| Import | `smile_marl.make("smile/SwimmerJoints-v0")` or `pettingzoo.make("parallel", "smile/SwimmerJoints-v0")` |
| Agents | `joint_0, joint_1` (2 agents) |
| Action shape | `(1,)` per agent, float32, in the actuator's control range |
| Observation shape | `(6,)` per agent, float32 |
| State shape | `(8,)` float64, equal to `Swimmer-v5`'s observation |

## Agents

| Agent | MJCF joint | Type | Actuator | Control range | Gear |
| --- | --- | --- | --- | --- | --- |
| joint_0 | motor1_rot | hinge | (unnamed #0) | [-1, 1] | 150 |
| joint_1 | motor2_rot | hinge | (unnamed #1) | [-1, 1] | 150 |

## Observations

Agent `joint_i` observes `s_i ⊕ s_g`: its local state `s_i` (indices 0–1) and the global state
`s_g` (indices 2–5), all agents of equal width. `env.layout` holds the index maps
(`local_slice`, `global_slice`, `obs_index`) and `env.metadata["observation_layout"]` the same as
plain values; `env.decomposition.adjacency` is the kinematic adjacency between the agents' joints.

| Index | Part | Element |
| --- | --- | --- |
| 0 | s_i | qpos:<own joint> |
| 1 | s_i | qvel:<own joint> |
| 2 | s_g | qpos:free_body_rot |
| 3 | s_g | qvel:slider1 |
| 4 | s_g | qvel:slider2 |
| 5 | s_g | qvel:free_body_rot |

`state()` returns the single-robot observation (`state_space`), equal to Gymnasium's.

## Actions

Each agent sets the control of its joint's actuator: a float32 array of shape `(1,)`. Values outside
the control range are clipped to it (the control cost uses the clipped value; identical to Gymnasium
for in-range actions). A missing or unknown agent, a wrong shape or dtype, or a NaN/Inf raises a
ValueError naming the agent, before the simulation moves.

## Rewards

`reward = forward_reward_weight * x_velocity - ctrl_cost_weight * Σ_i a_i²`, the same for every
agent. Infos: `reward_forward`, `reward_ctrl`, `x_position`, `y_position`, `distance_from_origin`,
`x_velocity`, `y_velocity`, `unstable`.

## Starting state

`qpos = qpos0 + U(±reset_noise_scale)`, `qvel = U(±reset_noise_scale)`, as `Swimmer-v5`.

## Episode end

Never terminates. Truncated after `max_cycles` steps. A simulation that diverges (MuJoCo reports a bad `qpos`/`qvel`/`qacc`, or the state is not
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
| `xml_file` | `'swimmer.xml'` |
| `frame_skip` | `4` |
| `forward_reward_weight` | `1.0` |
| `ctrl_cost_weight` | `0.0001` |
| `reset_noise_scale` | `0.1` |
| `exclude_current_positions_from_observation` | `True` |

## Version history

* v0: initial release (smile_marl 0.1.0), physics and reward identical to Gymnasium `Swimmer-v5`.
"""

from __future__ import annotations

from smile_marl.envs._aec import aec_constructor
from smile_marl.envs.joints_env import JointsEnv
from smile_marl.envs.robots import Swimmer

__all__ = ["SwimmerJointsEnv", "env", "parallel_env"]


class SwimmerJointsEnv(JointsEnv):
    __doc__ = __doc__
    robot_cls = Swimmer
    env_id = "smile/SwimmerJoints-v0"


parallel_env = SwimmerJointsEnv
env = aec_constructor(SwimmerJointsEnv)
