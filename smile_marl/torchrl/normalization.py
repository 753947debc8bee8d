"""Running observation normalisation shared across the sub-envs of a batched env.

TorchRL's ``VecNormV2`` keeps one set of statistics per sub-env of a batched env (shape
``[N, n, d]``), so each robot would be normalised by its own short history; this transform keeps
one running mean and variance per *feature* (``[n, d]`` for ``("joint", "observation")``, ``[S]``
for ``state``), pooled over the sub-envs, as CleanRL's ``NormalizeObservation`` does for one env,
and clips the result to ``±clip``. Statistics are buffers (saved with the transform's
``state_dict``); ``frozen=True`` stops updates (evaluation).

:class:`NormalizedEnv` is ``TransformedEnv(base, RunningNorm(...))`` that keeps the batched
env's fused ``step_and_maybe_reset`` (TorchRL's generic ``TransformedEnv`` path re-walks the
keys, runs the inverse transforms and ``step_mdp`` on every call): the same TensorDicts, bit for
bit (tested against the generic path).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.envs import TransformedEnv
from torchrl.envs.transforms import Compose, Transform

from smile_marl.torchrl.env import JointsTorchRLEnv

__all__ = ["NormalizedEnv", "RunningNorm", "normalized"]


def normalized(
    x: torch.Tensor, mean: torch.Tensor, var: torch.Tensor, *, eps: float, clip: float
) -> torch.Tensor:
    """``(x - mean) / sqrt(var + eps)`` in ``x``'s dtype, clipped to ``[-clip, clip]``."""
    y = (x - mean.to(x.dtype)) / torch.sqrt(var.to(x.dtype) + eps)
    return y.clamp(-clip, clip)


class RunningNorm(Transform):
    """Normalise ``in_keys`` in place by running statistics pooled over the batch dimensions.

    Args:
        in_keys: the observation keys, e.g. ``[("joint", "observation"), "state"]``.
        shapes: each key's feature shape, without the env's batch dimensions.
        clip: normalised values are clipped to ``[-clip, clip]``.
        eps: added to the variance.
    """

    def __init__(
        self,
        in_keys: Sequence,
        shapes: Sequence[Sequence[int]],
        *,
        clip: float = 10.0,
        eps: float = 1e-8,
    ) -> None:
        super().__init__(in_keys=list(in_keys), out_keys=list(in_keys))
        if len(shapes) != len(self.in_keys):
            raise ValueError(
                f"need one shape per key: {len(self.in_keys)} keys, {len(shapes)} shapes"
            )
        self.clip, self.eps, self.frozen = float(clip), float(eps), False
        for i, shape in enumerate(shapes):
            self.register_buffer(f"mean_{i}", torch.zeros(tuple(shape), dtype=torch.float64))
            self.register_buffer(f"var_{i}", torch.ones(tuple(shape), dtype=torch.float64))
            self.register_buffer(f"count_{i}", torch.tensor(1e-4, dtype=torch.float64))
        self._shapes = [tuple(s) for s in shapes]

    def _update(self, i: int, x: torch.Tensor) -> None:
        flat = x.detach().reshape(-1, *self._shapes[i]).double()
        n = flat.shape[0]
        mean, var = flat.mean(0), flat.var(0, unbiased=False)
        m, v, c = getattr(self, f"mean_{i}"), getattr(self, f"var_{i}"), getattr(self, f"count_{i}")
        delta, total = mean - m, c + n
        new_mean = m + delta * n / total
        m2 = v * c + var * n + delta.square() * c * n / total
        m.copy_(new_mean)
        v.copy_(m2 / total)
        c.copy_(total)

    def update(self, i: int, x: torch.Tensor) -> None:
        """Take the samples ``x`` of ``in_keys[i]`` into its statistics (also when frozen)."""
        self._update(i, x)

    def normalize(self, i: int, x: torch.Tensor) -> torch.Tensor:
        """``x`` normalised by the statistics of ``in_keys[i]`` (no update), clipped."""
        m, v = getattr(self, f"mean_{i}"), getattr(self, f"var_{i}")
        return normalized(x, m, v, eps=self.eps, clip=self.clip)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        for i, key in enumerate(self.in_keys):
            x = next_tensordict.get(key, None)
            if x is None:
                continue
            if not self.frozen:
                self._update(i, x)
            next_tensordict.set(key, self.normalize(i, x))
        return next_tensordict

    def _reset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        return self._call(tensordict_reset)

    def frozen_copy(self) -> RunningNorm:
        """A copy that normalises with the current statistics and never updates them."""
        # A new transform (a deepcopy would drag the parent env along), same statistics.
        clone = RunningNorm(copy.copy(self.in_keys), self._shapes, clip=self.clip, eps=self.eps)
        clone.load_state_dict(self.state_dict())
        clone.frozen = True
        return clone


class NormalizedEnv(TransformedEnv):
    """A batched smile_marl env with :class:`RunningNorm` on its observations, stepping through
    the env's fused ``step_and_maybe_reset`` (see the module docstring).

    The fused path runs when the transform is a ``RunningNorm`` (or a ``Compose`` of them only)
    and the base env's own fused path would (a ``JointsTorchRLEnv``, no ``run_type_checks`` or
    post-step-mdp hooks, a plain TensorDict of the env's batch size and device, no preset
    ``"next"`` or partial steps); anything else goes through ``TransformedEnv``'s generic path.

    Example:
        >>> import smile_marl
        >>> base = smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=4, seed=0)
        >>> env = NormalizedEnv(base, RunningNorm([("joint", "observation")], [(3, 7)]))
        >>> td = env.reset().update(env.full_action_spec.zero())
        >>> _, td = env.step_and_maybe_reset(td)
        >>> td["joint", "observation"].shape
        torch.Size([4, 3, 7])
    """

    def _fused_ok(self, tensordict: TensorDictBase) -> bool:
        base, transform = self.base_env, self.transform
        parts = list(transform) if type(transform) is Compose else [transform]
        return (
            type(self) is NormalizedEnv
            and isinstance(base, JointsTorchRLEnv)
            # (RunningNorm has no post-step-mdp hook: TransformedEnv's delegating one is a
            # no-op here, and the base env's is checked by its _fast_step_ok)
            and all(type(t) is RunningNorm for t in parts)
            and not self.run_type_checks
            and not self.__dict__.get("_torchrl_native_autoreset", False)
            and self.device == base.device
            and base._fast_step_ok(tensordict)
        )

    def _step_and_maybe_reset(
        self, tensordict: TensorDictBase
    ) -> tuple[TensorDictBase, TensorDictBase]:
        if not self._fused_ok(tensordict):
            return super()._step_and_maybe_reset(tensordict)
        # RunningNorm's _step normalises the new step; TransformedEnv's maybe_reset normalises
        # the resets too
        return self.base_env._fused_step_and_maybe_reset(
            tensordict, transform=self.transform._step, resetter=self
        )
