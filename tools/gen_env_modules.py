"""Write smile_marl/envs/*_joints_v0.py: each env's spec as its module docstring.

The tables (agents, observation layout, arguments) are generated from the code, and
tests/envs/test_docs.py checks they still match; rerun this after changing a robot:
    python tools/gen_env_modules.py
"""

from __future__ import annotations

import importlib
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

COMMON_ARGS = """\
| Argument | Default | Meaning |
| --- | --- | --- |
| `max_cycles` | `1000` | steps after which every agent is truncated (Gymnasium's TimeLimit) |
| `render_mode` | `None` | `"rgb_array"` or `"depth_array"` (headless with `MUJOCO_GL=egl`), or `"human"` with a display |
| `width`, `height` | `480` | rendered image size |
| `camera_id`, `camera_name` | `None` | camera to render from (default: Gymnasium's camera for this robot) |
| `per_agent_ctrl_cost` | `False` | if True, each agent pays only its own control cost (deviates from Gymnasium) |
| `state_dtype` | `"float64"` | `state()`'s dtype: `"float64"` (Gymnasium's observation, bit for bit) or `"float32"` (what a centralised critic in TorchRL or BenchMARL takes without `DoubleToFloat`) |
| `obs_k` | `0` | observation depth (MaMuJoCo's `agent_obsk`): `s_i` also holds the local states of the joints within `obs_k` hops of agent `i`'s in the kinematic adjacency, nearest first, zero-padded at the end to equal widths (`env.layout.neighbours`, `env.layout.pad_mask`) |
| `partition` | `"joints"` | one agent per actuated joint (`joint_<i>`); or a MaMuJoCo factorization of this robot (`"2x3"`, ...) or a list of groups of actuator or joint names: one agent per group (`agent_<g>`), acting on its actuators in order (actions as wide as the largest group, the rest padding: `env.partition.pad_mask`) and observing its joints' local states (`smile_marl.envs.partitions`) |"""

ROBOTS = {
    "half_cheetah": dict(
        cls="HalfCheetahJointsEnv",
        robot="HalfCheetah",
        env_id="smile/HalfCheetahJoints-v0",
        title="HalfCheetah, one agent per joint",
        description="""Gymnasium's `HalfCheetah-v5` (a planar cat-like runner: torso, back and front legs with
thigh, shin and foot) split into 6 agents, one per actuated hinge joint. The torso's root joints
(`rootx`, `rootz`, `rooty`) are not actuated: they form the global state.""",
        reward="""`reward = forward_reward_weight * x_velocity - ctrl_cost_weight * Σ_i a_i²`, the same for every
agent (`x_velocity` is the torso's x displacement over one step divided by `dt = 0.05`). Infos carry
`reward_forward` and `reward_ctrl` (summing to the reward), `x_position`, `x_velocity` and
`unstable`, with the same keys at reset (terms 0 there).""",
        start="""`qpos = qpos0 + U(-reset_noise_scale, reset_noise_scale)`, `qvel = reset_noise_scale * N(0, 1)`,
drawn from `np_random` in Gymnasium's order: `reset(seed=s)` equals `HalfCheetah-v5`'s `reset(seed=s)`.""",
        end="""Never terminates. Every agent is truncated after `max_cycles` steps (1000).""",
    ),
    "hopper": dict(
        cls="HopperJointsEnv",
        robot="Hopper",
        env_id="smile/HopperJoints-v0",
        title="Hopper, one agent per joint",
        description="""Gymnasium's `Hopper-v5` (a planar one-legged hopper: torso, thigh, leg, foot) split into 3
agents, one per actuated hinge joint. The root joints (`rootx`, `rootz`, `rooty`) form the global
state. Velocities in the observation are clipped to ±10, as in Gymnasium.""",
        reward="""`reward = forward_reward_weight * x_velocity + healthy_reward * is_healthy - ctrl_cost_weight * Σ_i a_i²`,
the same for every agent. Infos: `reward_forward`, `reward_ctrl`, `reward_survive` (summing to the
reward), `x_position`, `z_distance_from_origin`, `x_velocity`, `unstable`.""",
        start="""`qpos = qpos0 + U(±reset_noise_scale)`, `qvel = U(±reset_noise_scale)`, as `Hopper-v5`.""",
        end="""Every agent terminates when the hopper is unhealthy (`terminate_when_unhealthy`): an element of
`qpos[2:], qvel` leaves `healthy_state_range`, the torso height leaves `healthy_z_range` or its
angle leaves `healthy_angle_range` (all open intervals). Truncated after `max_cycles` steps.""",
    ),
    "walker2d": dict(
        cls="Walker2dJointsEnv",
        robot="Walker2d",
        env_id="smile/Walker2dJoints-v0",
        title="Walker2d, one agent per joint",
        description="""Gymnasium's `Walker2d-v5` (a planar biped: torso and two legs of thigh, leg, foot) split into 6
agents, one per actuated hinge joint. The root joints form the global state. Velocities in the
observation are clipped to ±10, as in Gymnasium.""",
        reward="""`reward = forward_reward_weight * x_velocity + healthy_reward * is_healthy - ctrl_cost_weight * Σ_i a_i²`,
the same for every agent. Infos: `reward_forward`, `reward_ctrl`, `reward_survive`, `x_position`,
`z_distance_from_origin`, `x_velocity`, `unstable`.""",
        start="""`qpos = qpos0 + U(±reset_noise_scale)`, `qvel = U(±reset_noise_scale)`, as `Walker2d-v5`.""",
        end="""Every agent terminates when the torso height leaves `healthy_z_range` or its angle leaves
`healthy_angle_range` (if `terminate_when_unhealthy`). Truncated after `max_cycles` steps.""",
    ),
    "swimmer": dict(
        cls="SwimmerJointsEnv",
        robot="Swimmer",
        env_id="smile/SwimmerJoints-v0",
        title="Swimmer, one agent per joint",
        description="""Gymnasium's `Swimmer-v5` (three capsules in a viscous fluid) split into 2 agents, one per
actuated hinge joint. The free planar root (`slider1`, `slider2`, `free_body_rot`) forms the global
state. Note: PPO on Swimmer needs γ close to 1 (≈0.9999) to learn to swim.""",
        reward="""`reward = forward_reward_weight * x_velocity - ctrl_cost_weight * Σ_i a_i²`, the same for every
agent. Infos: `reward_forward`, `reward_ctrl`, `x_position`, `y_position`, `distance_from_origin`,
`x_velocity`, `y_velocity`, `unstable`.""",
        start="""`qpos = qpos0 + U(±reset_noise_scale)`, `qvel = U(±reset_noise_scale)`, as `Swimmer-v5`.""",
        end="""Never terminates. Truncated after `max_cycles` steps.""",
    ),
    "ant": dict(
        cls="AntJointsEnv",
        robot="Ant",
        env_id="smile/AntJoints-v0",
        title="Ant, one agent per joint",
        description="""Gymnasium's `Ant-v5` (a quadruped: torso and four legs of hip and ankle) split into 8 agents, one
per actuated hinge joint, in the XML's actuator order (hip_4, ankle_4, hip_1, …). Each agent's local
state holds its joint's position and velocity and the (clipped) external contact force of the body
its joint moves; the torso's free joint and the forces on the torso and the welded upper legs form
the global state.""",
        reward="""`reward = forward_reward_weight * x_velocity + healthy_reward * is_healthy - ctrl_cost_weight * Σ_i a_i²
- contact_cost_weight * Σ clip(cfrc_ext, contact_force_range)²`, the same for every agent, where
`x_velocity` is the main body's. Infos: `reward_forward`, `reward_ctrl`, `reward_contact`,
`reward_survive`, `x_position`, `y_position`, `distance_from_origin`, `x_velocity`, `y_velocity`,
`unstable`.""",
        start="""`qpos = qpos0 + U(±reset_noise_scale)`, `qvel = reset_noise_scale * N(0, 1)`, as `Ant-v5`.""",
        end="""Every agent terminates when the state is not finite or the torso height leaves `healthy_z_range`
(closed interval; if `terminate_when_unhealthy`). Truncated after `max_cycles` steps.""",
    ),
    "humanoid": dict(
        cls="HumanoidJointsEnv",
        robot="Humanoid",
        env_id="smile/HumanoidJoints-v0",
        title="Humanoid, one agent per joint",
        description="""Gymnasium's `Humanoid-v5` split into 17 agents, one per actuated hinge joint (abdomen, hips,
knees, shoulders, elbows). A body moved by several joints (a hip's x, y and z joints) gives its
per-body features (`cinert`, `cvel`, `cfrc_ext`) to each of those agents; the torso's free joint
and the bodies no joint moves (torso, feet) form the global state.""",
        reward="""`reward = forward_reward_weight * x_velocity + healthy_reward * is_healthy - ctrl_cost_weight * Σ_i ctrl_i²
- clip(contact_cost_weight * Σ cfrc_ext², contact_cost_range)`, the same for every agent, where
`x_velocity` is the centre of mass's. Infos: `reward_survive`, `reward_forward`, `reward_ctrl`,
`reward_contact`, `x_position`, `y_position`, `tendon_length`, `tendon_velocity`,
`distance_from_origin`, `x_velocity`, `y_velocity`, `unstable`.""",
        start="""`qpos = qpos0 + U(±reset_noise_scale)`, `qvel = U(±reset_noise_scale)`, as `Humanoid-v5`.""",
        end="""Every agent terminates when the torso height leaves `healthy_z_range` (open interval; if
`terminate_when_unhealthy`). Truncated after `max_cycles` steps.""",
    ),
    "many_segment_swimmer": dict(
        cls="ManySegmentSwimmerJointsEnv",
        robot="ManySegmentSwimmer",
        env_id="smile/ManySegmentSwimmerJoints-v0",
        title="A swimmer of N segments, one agent per joint",
        description="""A generated planar chain of `n_segments` capsules (default 10) joined by `n_segments - 1`
actuated hinges, with Swimmer-v5's fluid, densities, armature, gear and reward: for studying how
coordination methods scale with the number of agents. `n_segments=3` has Swimmer-v5's physics.
The tables below are for the default `n_segments=10`; agent `joint_k` drives `motor{k+1}_rot`.""",
        reward="""As Swimmer: `reward = forward_reward_weight * x_velocity - ctrl_cost_weight * Σ_i a_i²`, the
same for every agent, with Swimmer's info keys.""",
        start="""`qpos = qpos0 + U(±reset_noise_scale)`, `qvel = U(±reset_noise_scale)`.""",
        end="""Never terminates. Truncated after `max_cycles` steps.""",
    ),
}

TEMPLATE = '''"""# {title}: `{env_id}`

{description}

This module defines the ParallelEnv class `{cls}` (also `parallel_env`) and the AEC form `env`.

| | |
| --- | --- |
| Import | `smile_marl.make("{env_id}")` or `pettingzoo.make("parallel", "{env_id}")` |
| Agents | `{agents}` ({n} agents) |
| Action shape | `(1,)` per agent, float32, in the actuator's control range |
| Observation shape | `({obs_dim},)` per agent, float32 |
| State shape | `({state_dim},)` float64, equal to {gym_obs} |

## Agents

{agents_table}

## Observations

Agent `joint_i` observes `s_i ⊕ s_g`: its local state `s_i` (indices {ls}) and the global state
`s_g` (indices {gs}), all agents of equal width. `env.layout` holds the index maps
(`local_slice`, `global_slice`, `obs_index`) and `env.metadata["observation_layout"]` the same as
plain values; `env.decomposition.adjacency` is the kinematic adjacency between the agents' joints.

{obs_table}

`state()` returns the single-robot observation (`state_space`), equal to Gymnasium's.

## Actions

Each agent sets the control of its joint's actuator: a float32 array of shape `(1,)`. Values outside
the control range are clipped to it (the control cost uses the clipped value; identical to Gymnasium
for in-range actions). A missing or unknown agent, a wrong shape or dtype, or a NaN/Inf raises a
ValueError naming the agent, before the simulation moves.

## Rewards

{reward}

## Starting state

{start}

## Episode end

{end} A simulation that diverges (MuJoCo reports a bad `qpos`/`qvel`/`qacc`, or the state is not
finite) truncates every agent with `infos[agent]["unstable"] = True`, reward 0 and a finite
observation. Stepping after the episode ended raises a RuntimeError.

## Arguments

{common_args}

Gymnasium v5 arguments of this robot, with Gymnasium's defaults:

{args_table}

## Version history

* v0: initial release (smile_marl 0.1.0), physics and reward identical to Gymnasium `{gym_id}`.
"""

from __future__ import annotations

from smile_marl.envs._aec import aec_constructor
from smile_marl.envs.joints_env import JointsEnv
from smile_marl.envs.robots import {robot}

__all__ = ["{cls}", "env", "parallel_env"]


class {cls}(JointsEnv):
    __doc__ = __doc__
    robot_cls = {robot}
    env_id = "{env_id}"


parallel_env = {cls}
env = aec_constructor({cls})
'''


def main() -> None:
    from smile_marl.envs import robots, spec_tables
    from smile_marl.envs.joints_env import JointsEnv

    for stem, spec in ROBOTS.items():
        robot = getattr(robots, spec["robot"])
        cls = type(spec["cls"], (JointsEnv,), {"robot_cls": robot, "env_id": spec["env_id"]})
        e = cls()
        lay = e.layout
        agents = e.possible_agents
        gym_id = robot.gymnasium_id or "Swimmer-v5 (for n_segments=3)"
        text = TEMPLATE.format(
            **spec,
            agents=", ".join(agents[:3]) + (", …, " + agents[-1] if len(agents) > 3 else ""),
            n=len(agents),
            obs_dim=lay.obs_dim,
            state_dim=lay.state_dim,
            gym_obs=f"`{gym_id}`'s observation"
            if robot.gymnasium_id
            else "a Swimmer-v5-style observation",
            gym_id=gym_id,
            agents_table=spec_tables.agents_table(e),
            obs_table=spec_tables.observation_table(e),
            args_table=spec_tables.arguments_table(e),
            ls=f"{lay.local_slice.start}–{lay.local_slice.stop - 1}",
            gs=f"{lay.global_slice.start}–{lay.global_slice.stop - 1}",
            common_args=COMMON_ARGS,
        )
        path = ROOT / "smile_marl" / "envs" / f"{stem}_joints_v0.py"
        path.write_text(text)
        importlib.invalidate_caches()
        print("wrote", path.relative_to(ROOT))


if __name__ == "__main__":
    main()
