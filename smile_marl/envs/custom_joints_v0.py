"""# Your own robot, one agent per joint: `smile/CustomJoints-v0`

Any MJCF file whose robot has a free or planar root, split into one agent per actuator that
moves joints (a joint actuator: its hinge or slide joint; a tendon actuator: the joints its
tendon couples, see `smile_marl.envs.decomposition`), with a Gymnasium-style reward. Without `xml_file` it loads
the planar four-joint crawler that ships with smile_marl (`smile_marl/envs/assets/crawler.xml`).

This module defines the ParallelEnv class `CustomJointsEnv` (also `parallel_env`) and the AEC form `env`.

| | |
| --- | --- |
| Import | `smile_marl.make("smile/CustomJoints-v0", xml_file="my_robot.xml")` or `pettingzoo.make("parallel", "smile/CustomJoints-v0", xml_file=...)` |
| Agents | `joint_0, …, joint_{n-1}`: one per actuator, in the XML's actuator order |
| Action shape | `(1,)` per agent, float32, in the actuator's control range (unbounded where `ctrllimited` is off) |
| Observation shape | `(L + G,)` per agent, float32, equal for all agents |
| State shape | `(S,)` float64: `qpos` without the root's x (and y), then `qvel` |

## Agents

One agent per actuator, in the XML's actuator order, each driving one hinge or slide joint or a
tendon (`env.decomposition` names them; `agent_joints` lists each one's joints; an agent of a
tendon over several joints observes all of them, narrower local states zero-padded at the end:
`env.layout.pad_mask`). Actuators that move no joint (site thrusters) are an error unless
`ignore_actuators` names them. The default crawler's:

| Agent | MJCF joint | Type | Actuator | Control range | Gear |
| --- | --- | --- | --- | --- | --- |
| joint_0 | back_hip | hinge | back_hip | [-1, 1] | 60 |
| joint_1 | back_knee | hinge | back_knee | [-1, 1] | 40 |
| joint_2 | front_hip | hinge | front_hip | [-1, 1] | 60 |
| joint_3 | front_knee | hinge | front_knee | [-1, 1] | 40 |

## The root

The first body under the world that has joints is the root; its joints come first in `qpos`,
no actuator drives them, and they are the global state:

* a **free** joint: progress is the root's (x, y), forward reward on x, height `qpos[2]`; the
  state skips x and y (as `Ant-v5`'s);
* **planar** slide/hinge joints starting with a slide along x (`rootx`), optionally a slide
  along y next (progress in x and y, as `Swimmer-v5`'s) and one along z (the height); the state
  skips the x (and y) slides (as `Hopper-v5`'s).

A fixed base, a ball joint, or a first slide not along x is refused with a ValueError naming the
body and its joints; so is an actuator that drives something other than a hinge or slide joint
(a tendon, a site) or a joint another actuator drives (`Decomposition.from_model`).

## Observations

Agent `joint_i` observes `s_i ⊕ s_g`: its own joint's position and velocity (`s_i`, width `L`)
and the global state `s_g` (width `G`: the root's position without x/y, its velocity). The index
maps are `env.layout` (`local_slice`, `global_slice`, `obs_index`), the same as plain values in
`env.metadata["observation_layout"]`; `env.decomposition.adjacency` is the kinematic adjacency
of the agents' joints. The default crawler's layout:

| Index | Part | Element |
| --- | --- | --- |
| 0 | s_i | qpos:<own joint> |
| 1 | s_i | qvel:<own joint> |
| 2 | s_g | qpos:rootz |
| 3 | s_g | qpos:rooty |
| 4 | s_g | qvel:rootx |
| 5 | s_g | qvel:rootz |
| 6 | s_g | qvel:rooty |

## Rewards

Every agent receives the team reward

    reward = forward_reward_weight · (x_after − x_before) / dt
             − ctrl_cost_weight · Σ_j a_j²
             + healthy_reward · [z in healthy_z_range]        (only where healthy_z_range is set)

with `dt = frame_skip · timestep` and x, z the root's. `infos[agent]` holds the terms
(`reward_forward`, `reward_ctrl`, `reward_survive` where set), `x_position` (`y_position`),
`x_velocity` (`y_velocity`) for a root that moves in x and y.

## Starting state

`init_qpos`, `init_qvel` (the XML's) plus uniform noise in `[-reset_noise_scale,
reset_noise_scale]` on every `qpos` and `qvel` entry.

## Episode end

With `healthy_z_range = (low, high)` and `terminate_when_unhealthy`, every agent terminates when
the root's height leaves the open interval (off by default: no termination). Truncated after
`max_cycles` steps. A simulation that diverges (MuJoCo reports a bad `qpos`/`qvel`/`qacc`, or
the state is not finite) truncates every agent with `infos[agent]["unstable"] = True`, reward 0
and a finite observation. Stepping after the episode ended raises a RuntimeError.

## Arguments

The robot's arguments, with their defaults:

| Argument | Default |
| --- | --- |
| `xml_file` | `None` |
| `ignore_actuators` | `()` |
| `frame_skip` | `5` |
| `forward_reward_weight` | `1.0` |
| `ctrl_cost_weight` | `0.1` |
| `healthy_reward` | `1.0` |
| `healthy_z_range` | `None` |
| `terminate_when_unhealthy` | `True` |
| `reset_noise_scale` | `0.1` |
| `exclude_current_positions_from_observation` | `True` |

* `xml_file`: the MJCF file (a path; `None`: the crawler); a relative path resolves against the
  working folder.
* `ignore_actuators`: names of actuators left out (never driven: their control stays 0), e.g.
  site thrusters, which move no joint and are otherwise refused.
* `frame_skip`: MuJoCo steps per env step; `forward_reward_weight`, `ctrl_cost_weight`,
  `healthy_reward`: the reward's weights (above).
* `healthy_z_range`: `(low, high)` for the root's height; `None`: no health check, no
  survive reward, no termination. `terminate_when_unhealthy`: end the episode when unhealthy.
* `reset_noise_scale`: half-width of the uniform reset noise;
  `exclude_current_positions_from_observation`: leave the root's x (and y) out of the state.

Every joint-agent env's arguments:

| Argument | Default | Meaning |
| --- | --- | --- |
| `max_cycles` | `1000` | steps after which every agent is truncated (Gymnasium's TimeLimit) |
| `render_mode` | `None` | `"rgb_array"` or `"depth_array"` (headless with `MUJOCO_GL=egl`), or `"human"` with a display |
| `width`, `height` | `480` | rendered image size |
| `camera_id`, `camera_name` | `None` | camera to render from (default: MuJoCo's free camera) |
| `per_agent_ctrl_cost` | `False` | if True, each agent pays only its own control cost |
| `state_dtype` | `"float64"` | `state()`'s dtype, `"float64"` or `"float32"` (for a centralised critic) |
| `obs_k` | `0` | observation depth (MaMuJoCo's `agent_obsk`): `s_i` also holds the local states of the joints within `obs_k` hops, zero-padded to equal widths (`env.layout.neighbours`, `env.layout.pad_mask`) |
| `partition` | `"joints"` | one agent per actuator; or a list of groups of actuator or joint names: one agent per group (`smile_marl.envs.partitions`) |

## Version history

* v0: initial release (smile_marl 0.1.0).
"""

from __future__ import annotations

from smile_marl.envs._aec import aec_constructor
from smile_marl.envs.custom_robot import CustomRobot
from smile_marl.envs.joints_env import JointsEnv

__all__ = ["CustomJointsEnv", "env", "parallel_env"]


class CustomJointsEnv(JointsEnv):
    __doc__ = __doc__
    robot_cls = CustomRobot
    env_id = "smile/CustomJoints-v0"


parallel_env = CustomJointsEnv
env = aec_constructor(CustomJointsEnv)
