"""load_trained: acting from a run dir, the fast path equal to the full TorchRL policy."""

from __future__ import annotations

import numpy as np
import pytest

import smile_marl
from smile_marl.algos import train
from smile_marl.algos.trained import load_trained


@pytest.mark.integration
@pytest.mark.parametrize(
    "overrides",
    [("doi=apodt",), ("doi=attention",), ("doi=none", "env.view=robot"), ("doi=podt",)],
)
def test_act_equals_the_policy_module(tiny_cfg, overrides) -> None:
    cfg = tiny_cfg("env=hopper", *overrides)
    train.run(cfg)
    run = load_trained(cfg.run_dir)
    assert run.env_id == "smile/HopperJoints-v0"
    env = smile_marl.make(run.env_id)
    obs, _ = env.reset(seed=5)
    for _ in range(20):
        a, w = run.act(obs, env.state())
        b, w_ref = run.act_reference(obs, env.state())
        assert set(a) == set(env.possible_agents)
        for k in a:
            np.testing.assert_array_equal(a[k], b[k])
        np.testing.assert_array_equal(w, w_ref)
        obs, _, term, trunc, _ = env.step(a)
        if any(term.values()) or any(trunc.values()):
            obs, _ = env.reset()
    with pytest.raises(ValueError, match=r"observations: missing agent\(s\) \['joint_0'\]"):
        run.act({k: v for k, v in obs.items() if k != "joint_0"}, env.state())
