"""Updates per second of the off-policy rules against CleanRL's loops, side by side.

    python benchmarks/offpolicy_update.py [--env halfcheetah] [--threads 1] [--rounds 15]

One "update" is one frame's learning at one update per frame (UTD 1), the replay batch's
sampling included, batch 256, 256×256 MLPs:

* ``td3``, ``sac``: smile_marl's ``TD3Learner.update`` / ``SACLearner.update`` (TorchRL's
  ``TD3Loss`` / ``SACLoss``, ``SoftUpdate``, fused Adam) on a batch from ``Replay.sample()``
  (TorchRL's ``ReplayBuffer``);
* their references: the loop bodies of CleanRL's ``td3_continuous_action.py`` and
  ``sac_continuous_action.py`` (vwxyzjn/cleanrl, master), transcribed with CleanRL's own
  networks (``Actor``, ``QNetwork``), optimisers (Adam, not fused), ``policy_frequency=2``
  (SAC: the actor and α stepped twice every second frame) and the per-parameter Polyak loop,
  on a batch drawn as SB3's ``ReplayBuffer.sample`` draws it (numpy indices, a tensor copy per
  field);
* ``matd3`` (``doi=none`` and ``doi=apodt``, A-PODT's shipped settings) and ``masac``
  (``doi=none``): smile_marl's per-joint learners on the same robot, for the cost of the graph.

Ratios are CleanRL's median ms over ours (> 1: ours is faster). Medians over ``--rounds`` rounds
of 10 updates each, the rules interleaved.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parent))
from update_breakdown import median_ms  # the sibling benchmark's helper

ENVS = {"halfcheetah": "smile/HalfCheetahJoints-v0", "hopper": "smile/HopperJoints-v0",
        "walker2d": "smile/Walker2dJoints-v0"}  # fmt: skip
ROWS = 100_000  # transitions in each buffer


# -- CleanRL's networks (td3_continuous_action.py, sac_continuous_action.py) --------------------
class CleanRLQNetwork(nn.Module):
    def __init__(self, S: int, A: int) -> None:
        super().__init__()
        self.fc1, self.fc2, self.fc3 = nn.Linear(S + A, 256), nn.Linear(256, 256), nn.Linear(256, 1)

    def forward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        x = torch.cat([x, a], 1)
        return self.fc3(F.relu(self.fc2(F.relu(self.fc1(x)))))


class CleanRLTD3Actor(nn.Module):
    def __init__(self, S: int, A: int) -> None:
        super().__init__()
        self.fc1, self.fc2, self.fc_mu = nn.Linear(S, 256), nn.Linear(256, 256), nn.Linear(256, A)
        self.register_buffer("action_scale", torch.ones(A))
        self.register_buffer("action_bias", torch.zeros(A))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = torch.tanh(self.fc_mu(F.relu(self.fc2(F.relu(self.fc1(x))))))
        return x * self.action_scale + self.action_bias


class CleanRLSACActor(nn.Module):
    LOG_STD_MAX, LOG_STD_MIN = 2, -5

    def __init__(self, S: int, A: int) -> None:
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(S, 256), nn.Linear(256, 256)
        self.fc_mean, self.fc_logstd = nn.Linear(256, A), nn.Linear(256, A)
        self.register_buffer("action_scale", torch.ones(A))
        self.register_buffer("action_bias", torch.zeros(A))

    def get_action(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x = F.relu(self.fc2(F.relu(self.fc1(x))))
        mean, log_std = self.fc_mean(x), torch.tanh(self.fc_logstd(x))
        log_std = self.LOG_STD_MIN + 0.5 * (self.LOG_STD_MAX - self.LOG_STD_MIN) * (log_std + 1)
        normal = torch.distributions.Normal(mean, log_std.exp())
        x_t = normal.rsample()
        y_t = torch.tanh(x_t)
        action = y_t * self.action_scale + self.action_bias
        log_prob = normal.log_prob(x_t) - torch.log(self.action_scale * (1 - y_t.pow(2)) + 1e-6)
        return action, log_prob.sum(1, keepdim=True), torch.tanh(mean) * self.action_scale


class SB3Batch:
    """SB3 ``ReplayBuffer.sample``'s work: numpy indices, one tensor copy per field."""

    def __init__(self, S: int, A: int, rng: np.random.Generator) -> None:
        self.obs = rng.standard_normal((ROWS, S)).astype(np.float32)
        self.next_obs = rng.standard_normal((ROWS, S)).astype(np.float32)
        self.actions = rng.uniform(-1, 1, (ROWS, A)).astype(np.float32)
        self.rewards = rng.standard_normal((ROWS, 1)).astype(np.float32)
        self.dones = np.zeros((ROWS, 1), dtype=np.float32)

    def sample(self, B: int) -> SimpleNamespace:
        i = np.random.randint(0, ROWS, size=B)  # noqa: NPY002 - SB3's own call
        t = lambda a: torch.tensor(a[i])  # noqa: E731
        return SimpleNamespace(observations=t(self.obs), actions=t(self.actions),
                               next_observations=t(self.next_obs), rewards=t(self.rewards),
                               dones=t(self.dones))  # fmt: skip


def polyak(net: nn.Module, target: nn.Module, tau: float) -> None:
    for param, target_param in zip(net.parameters(), target.parameters()):
        target_param.data.copy_(tau * param.data + (1 - tau) * target_param.data)


def cleanrl_td3(S: int, A: int, rb: SB3Batch, B: int) -> object:
    gamma, tau, policy_noise, noise_clip, policy_frequency = 0.99, 0.005, 0.2, 0.5, 2
    actor, qf1, qf2 = CleanRLTD3Actor(S, A), CleanRLQNetwork(S, A), CleanRLQNetwork(S, A)
    target_actor, qf1_target, qf2_target = (
        CleanRLTD3Actor(S, A),
        CleanRLQNetwork(S, A),
        CleanRLQNetwork(S, A),
    )
    target_actor.load_state_dict(actor.state_dict())
    qf1_target.load_state_dict(qf1.state_dict())
    qf2_target.load_state_dict(qf2.state_dict())
    q_optimizer = torch.optim.Adam(list(qf1.parameters()) + list(qf2.parameters()), lr=3e-4)
    actor_optimizer = torch.optim.Adam(list(actor.parameters()), lr=3e-4)
    step = {"n": 0}

    def update() -> None:
        step["n"] += 1
        data = rb.sample(B)
        with torch.no_grad():
            clipped_noise = (torch.randn_like(data.actions) * policy_noise).clamp(
                -noise_clip, noise_clip
            ) * target_actor.action_scale
            next_state_actions = (target_actor(data.next_observations) + clipped_noise).clamp(-1, 1)
            qf1_next_target = qf1_target(data.next_observations, next_state_actions)
            qf2_next_target = qf2_target(data.next_observations, next_state_actions)
            min_qf_next_target = torch.min(qf1_next_target, qf2_next_target)
            next_q_value = data.rewards.flatten() + (1 - data.dones.flatten()) * gamma * (
                min_qf_next_target
            ).view(-1)
        qf1_a_values = qf1(data.observations, data.actions).view(-1)
        qf2_a_values = qf2(data.observations, data.actions).view(-1)
        qf_loss = F.mse_loss(qf1_a_values, next_q_value) + F.mse_loss(qf2_a_values, next_q_value)
        q_optimizer.zero_grad()
        qf_loss.backward()
        q_optimizer.step()
        if step["n"] % policy_frequency == 0:
            actor_loss = -qf1(data.observations, actor(data.observations)).mean()
            actor_optimizer.zero_grad()
            actor_loss.backward()
            actor_optimizer.step()
            polyak(actor, target_actor, tau)
            polyak(qf1, qf1_target, tau)
            polyak(qf2, qf2_target, tau)

    return update


def cleanrl_sac(S: int, A: int, rb: SB3Batch, B: int) -> object:
    gamma, tau, policy_frequency = 0.99, 0.005, 2
    actor, qf1, qf2 = CleanRLSACActor(S, A), CleanRLQNetwork(S, A), CleanRLQNetwork(S, A)
    qf1_target, qf2_target = CleanRLQNetwork(S, A), CleanRLQNetwork(S, A)
    qf1_target.load_state_dict(qf1.state_dict())
    qf2_target.load_state_dict(qf2.state_dict())
    q_optimizer = torch.optim.Adam(list(qf1.parameters()) + list(qf2.parameters()), lr=1e-3)
    actor_optimizer = torch.optim.Adam(list(actor.parameters()), lr=3e-4)
    target_entropy = -float(A)
    log_alpha = torch.zeros(1, requires_grad=True)
    a_optimizer = torch.optim.Adam([log_alpha], lr=1e-3)
    state = {"n": 0, "alpha": 1.0}

    def update() -> None:
        state["n"] += 1
        alpha = state["alpha"]
        data = rb.sample(B)
        with torch.no_grad():
            next_state_actions, next_state_log_pi, _ = actor.get_action(data.next_observations)
            qf1_next_target = qf1_target(data.next_observations, next_state_actions)
            qf2_next_target = qf2_target(data.next_observations, next_state_actions)
            min_qf_next_target = (
                torch.min(qf1_next_target, qf2_next_target) - alpha * next_state_log_pi
            )
            next_q_value = data.rewards.flatten() + (1 - data.dones.flatten()) * gamma * (
                min_qf_next_target
            ).view(-1)
        qf1_a_values = qf1(data.observations, data.actions).view(-1)
        qf2_a_values = qf2(data.observations, data.actions).view(-1)
        qf_loss = F.mse_loss(qf1_a_values, next_q_value) + F.mse_loss(qf2_a_values, next_q_value)
        q_optimizer.zero_grad()
        qf_loss.backward()
        q_optimizer.step()
        if state["n"] % policy_frequency == 0:
            for _ in range(policy_frequency):
                pi, log_pi, _ = actor.get_action(data.observations)
                min_qf_pi = torch.min(qf1(data.observations, pi), qf2(data.observations, pi))
                actor_loss = ((alpha * log_pi) - min_qf_pi).mean()
                actor_optimizer.zero_grad()
                actor_loss.backward()
                actor_optimizer.step()
                with torch.no_grad():
                    _, log_pi, _ = actor.get_action(data.observations)
                alpha_loss = (-log_alpha.exp() * (log_pi + target_entropy)).mean()
                a_optimizer.zero_grad()
                alpha_loss.backward()
                a_optimizer.step()
                state["alpha"] = log_alpha.exp().item()
        polyak(qf1, qf1_target, tau)
        polyak(qf2, qf2_target, tau)

    return update


# -- smile_marl's -------------------------------------------------------------------------
def _replay(S: int, R: int, B: int) -> object:
    from tensordict import TensorDict

    from smile_marl.algos.replay import Replay

    g = torch.Generator().manual_seed(0)
    buf = Replay(ROWS, batch_size=B, generator=torch.Generator().manual_seed(1))
    for _ in range(ROWS // 10_000):
        n = 10_000
        buf.extend(TensorDict({
            "observation": torch.randn(n, S, generator=g),
            "action": torch.rand(n, R, generator=g) * 2 - 1,
            ("next", "observation"): torch.randn(n, S, generator=g),
            ("next", "reward"): torch.randn(n, 1, generator=g),
            ("next", "terminated"): torch.zeros(n, 1, dtype=torch.bool),
            ("next", "done"): torch.zeros(n, 1, dtype=torch.bool),
        }, batch_size=[n]))  # fmt: skip
    return buf


def ours(learner: object, buf: object) -> object:
    def update() -> None:
        learner.update(buf.sample())  # type: ignore[attr-defined]

    return update


def main() -> None:
    from smile_marl.algos.masac import MASACLearner
    from smile_marl.algos.matd3 import MATD3Learner
    from smile_marl.algos.rule_configs import MASACSettings, MATD3Settings, SACSettings, TD3Settings
    from smile_marl.algos.sac import SACLearner
    from smile_marl.algos.td3 import TD3Learner
    from smile_marl.envs.batched import BatchedJointsEnv

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", choices=sorted(ENVS), default="halfcheetah")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--only", default="", help="comma-separated rows to time (default: all)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    np.random.seed(0)  # noqa: NPY002 - the global RNG SB3's sampling draws from
    env = BatchedJointsEnv(ENVS[args.env], 1, seed=0, nthread=1)
    S, A, B = env.layout.state_dim, len(env.ctrl_low), args.batch
    low, high = torch.as_tensor(env.ctrl_low).float(), torch.as_tensor(env.ctrl_high).float()
    buf, rb = _replay(S, A, B), SB3Batch(S, A, np.random.default_rng(0))
    apodt = _doi_kwargs("apodt")

    def joint(cls: type, d: object, method: str, kwargs: dict) -> object:
        s = SimpleNamespace(method=method, doi_kwargs=kwargs, gamma=0.99)
        return ours(cls(env, s, d), buf)

    fns = {
        "td3": lambda: ours(TD3Learner(S, A, low, high, TD3Settings(), gamma=0.99), buf),
        "cleanrl td3": lambda: cleanrl_td3(S, A, rb, B),
        "sac": lambda: ours(SACLearner(S, A, low, high, SACSettings(), gamma=0.99), buf),
        "cleanrl sac": lambda: cleanrl_sac(S, A, rb, B),
        "matd3 doi=none": lambda: joint(MATD3Learner, MATD3Settings(), "none", {}),
        "matd3 doi=apodt": lambda: joint(MATD3Learner, MATD3Settings(), "apodt", apodt),
        "masac doi=none": lambda: joint(MASACLearner, MASACSettings(), "none", {}),
    }
    if args.only:
        fns = {k: v for k, v in fns.items() if k in args.only.split(",")}
    ms = median_ms({k: make() for k, make in fns.items()}, args.rounds)  # type: ignore[misc]
    print(
        f"off-policy update (one frame's, UTD 1, sampling included), {args.env} (S={S}, A={A}), "
        f"batch {B}, 256x256, threads {args.threads}, torch {torch.__version__}"
    )
    print(f"{'rule':<18} {'ms (median)':>12} {'updates/s':>10} {'CleanRL/ours':>13}")
    refs = {"td3": "cleanrl td3", "sac": "cleanrl sac", "matd3 doi=none": "cleanrl td3",
            "matd3 doi=apodt": "cleanrl td3", "masac doi=none": "cleanrl sac"}  # fmt: skip
    for name, t in ms.items():
        ref = refs.get(name)
        ratio = f"{ms[ref] / t:>13.2f}" if ref in ms and ref != name else f"{'':>13}"
        print(f"{name:<18} {t:>12.2f} {1e3 / t:>10.0f} {ratio}")


def _doi_kwargs(method: str) -> dict:
    """The shipped ``configs/doi/<method>.yaml`` kwargs, ``top_k: auto`` left to the method."""
    import yaml

    from smile_marl.algos.train import CONFIG_DIR

    return dict(yaml.safe_load((Path(CONFIG_DIR) / "doi" / f"{method}.yaml").read_text())["kwargs"])


if __name__ == "__main__":
    main()
