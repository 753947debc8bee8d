"""The env half stands alone: no torch, torchrl, tensordict or wandb on import or use."""

from __future__ import annotations

import subprocess
import sys

import pytest


@pytest.mark.integration
def test_envs_import_and_run_without_the_torch_stack() -> None:
    code = (
        "import sys, smile_marl, pettingzoo\n"
        "env = pettingzoo.make('parallel', 'smile/HalfCheetahJoints-v0')\n"
        "env.reset(seed=0)\n"
        "env.step({a: env.action_space(a).sample() for a in env.agents})\n"
        "heavy = ('torch', 'torchrl', 'tensordict', 'wandb', 'hydra')\n"
        "bad = sorted(m for m in heavy if m in sys.modules)\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
