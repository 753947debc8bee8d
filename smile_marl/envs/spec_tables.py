"""Markdown tables for the env docstrings, generated from the decomposition.

Each env module's docstring embeds the tables printed by ``python -m smile_marl.envs.spec_tables
ENV_ID``; a test checks that they agree, so the documentation cannot drift from the code.
"""

from __future__ import annotations

import sys

from smile_marl.envs.joints_env import JointsEnv

__all__ = ["agents_table", "arguments_table", "observation_table"]


def agents_table(env: JointsEnv) -> str:
    d = env.decomposition
    model = env.model
    rows = [
        "| Agent | MJCF joint | Type | Actuator | Control range | Gear |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for i, agent in enumerate(d.agents):
        lo, hi = d.ctrl_range[i]
        act = d.actuator_names[i] if not d.actuator_names[i].startswith("#") else f"(unnamed #{i})"
        rows.append(
            f"| {agent} | {d.joint_names[i]} | {d.joint_types[i]} | {act} | "
            f"[{lo:g}, {hi:g}] | {model.actuator_gear[i, 0]:g} |"
        )
    return "\n".join(rows)


def observation_table(env: JointsEnv) -> str:
    lay = env.layout
    local = [
        lab.replace(f":{env.decomposition.joint_names[0]}", ":<own joint>")
        for lab in lay.observation_labels(0)[: lay.local_dim]
    ]
    glob = [lay.state_labels[k] for k in lay.global_index]
    rows = ["| Index | Part | Element |", "| --- | --- | --- |"]
    rows += [f"| {k} | s_i | {lab} |" for k, lab in enumerate(local)]
    rows += [f"| {lay.local_dim + k} | s_g | {lab} |" for k, lab in enumerate(glob)]
    return "\n".join(rows)


def _main(argv: list[str]) -> None:
    import smile_marl

    for env_id in argv or smile_marl.registered_ids():
        env = smile_marl.make(env_id)
        print(f"## {env_id}\n\n{agents_table(env)}\n\n{observation_table(env)}\n")
        print(f"{arguments_table(env)}\n")


def arguments_table(env: JointsEnv) -> str:
    """The robot's Gymnasium v5 arguments and their defaults."""
    rows = ["| Argument | Default |", "| --- | --- |"]
    rows += [f"| `{k}` | `{v!r}` |" for k, v in type(env.robot).defaults.items()]
    return "\n".join(rows)


if __name__ == "__main__":
    _main(sys.argv[1:])
