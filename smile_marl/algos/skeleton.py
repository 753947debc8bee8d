"""The run skeleton every learning rule trains in: seeding, checkpoint and resume over the
rule's components, the evaluation schedule, ``metrics.csv`` rows, progress, and the end of the
run. It knows no learning rule: PPO/A2C/REINFORCE (:mod:`.on_policy`), CEM (:mod:`.cem`), DDPG
(:mod:`.ddpg`) and a plugin's rule all use it the same way::

    from smile_marl.algos.skeleton import RunSkeleton, seed_run

    def run_my_rule(opened, s, settings):
        seed_run(s)                                     # torch, numpy and Python RNGs; threads
        ...build the env, the networks, the optimisers...
        run = RunSkeleton(
            opened, s,
            components={"policy": policy, "optim": optim, "rng": NumpyGenerator(rng)},
            evaluate=lambda frames: summary(s, "my_rule", returns_of(policy), frames=frames),
            metadata={"loss": "my_rule"},
        )                                               # resumed: components loaded
        while not run.done(...):
            ...one iteration: frames collected, an update...
            run.end_iteration({"charts/episodic_return": r, ...}, frames=run.frames + n,
                              seconds=dt, last=..., sps=n / dt, last_return=r, iterations=...)
        return run.finish()                             # final evaluation, eval.json, curve

A checkpoint is ``{"iteration", "frames", "elapsed", <component name>: its state_dict(), …,
"env_id", "method", "config", <metadata>}``, written atomically
(:func:`~smile_marl.runs.checkpoint.save_checkpoint`, safe to load). A component is anything
with ``state_dict()`` and ``load_state_dict(state)`` (a module, an optimiser, a collector) whose
state is tensors, numpy arrays and plain containers; :class:`TorchRNG`, :class:`NumpyGlobalRNG`,
:class:`PythonRNG`, :class:`NumpyGenerator`, :class:`TorchGenerator` and :class:`StateHooks`
make one of the RNGs and of anything with a getter and a setter. ``None`` stands for a component
a run does not have (stored as ``None``, never loaded). On a resume the components are loaded in
the order given, so that one whose loading has side effects (a collector's reset) comes before
what it would overwrite.
"""

from __future__ import annotations

import random
import sys
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import numpy as np

from smile_marl.errors import first_line
from smile_marl.runs.safe_files import printable

__all__ = [
    "NumpyGenerator",
    "NumpyGlobalRNG",
    "PythonRNG",
    "RunSkeleton",
    "StateHooks",
    "Stateful",
    "TorchGenerator",
    "TorchRNG",
    "seed_run",
]


class Stateful(Protocol):
    """What a checkpointed component has (``torch.nn.Module``, ``torch.optim.Optimizer``,
    TorchRL's collectors and transforms, :class:`~smile_marl.algos.on_policy.RewardScaler`)."""

    def state_dict(self) -> Any: ...

    def load_state_dict(self, state: Any) -> None: ...


def seed_run(s: Any) -> None:
    """Seed torch, numpy's and Python's global RNGs with ``s.seed``, set torch's thread count to
    ``s.threads`` and ask torch for deterministic kernels (same results run after run, and after
    a resume, on CPU). Call it first, before anything random is made."""
    import torch

    torch.set_num_threads(s.threads)
    torch.manual_seed(s.seed)
    np.random.seed(s.seed)  # noqa: NPY002 - for third-party code using the global RNG
    random.seed(s.seed)
    torch.use_deterministic_algorithms(True, warn_only=True)


# -- components for what has no state_dict of its own -------------------------------------------
class StateHooks:
    """A component from a getter and a setter: ``StateHooks(env.get_state, env.set_state)``."""

    def __init__(self, get: Callable[[], Any], put: Callable[[Any], None]) -> None:
        self._get, self._set = get, put

    def state_dict(self) -> Any:
        return self._get()

    def load_state_dict(self, state: Any) -> None:
        self._set(state)


class TorchRNG(StateHooks):
    """torch's global CPU RNG (``torch.get_rng_state``)."""

    def __init__(self) -> None:
        import torch

        super().__init__(torch.get_rng_state, torch.set_rng_state)


class NumpyGlobalRNG(StateHooks):
    """numpy's legacy global RNG (``np.random.get_state``)."""

    def __init__(self) -> None:
        super().__init__(np.random.get_state, np.random.set_state)


class PythonRNG(StateHooks):
    """Python's ``random`` module."""

    def __init__(self) -> None:
        super().__init__(random.getstate, random.setstate)


class NumpyGenerator(StateHooks):
    """A ``numpy.random.Generator`` (its bit generator's state)."""

    def __init__(self, rng: np.random.Generator) -> None:
        def put(state: Any) -> None:
            rng.bit_generator.state = state

        super().__init__(lambda: rng.bit_generator.state, put)


class TorchGenerator(StateHooks):
    """A ``torch.Generator``."""

    def __init__(self, gen: Any) -> None:
        super().__init__(gen.get_state, gen.set_state)


# -- the skeleton -------------------------------------------------------------------------------
_COUNTERS = ("iteration", "frames", "elapsed")


class RunSkeleton:
    """One run in its opened run dir (:class:`~smile_marl.runs.run_dir.OpenedRun`).

    Made once everything the rule trains is built: on a resume it loads every component from
    the run's checkpoint and takes up its counters; on a fresh run it writes the first
    checkpoint (a run can resume from its first moment). Either way it then opens the run's
    logger (``config.yaml`` and provenance first) and ``evals.jsonl``.

    Args:
        opened: the run dir, opened by :func:`~smile_marl.runs.run_dir.open_run`.
        s: the run's :class:`~smile_marl.algos.config.TrainSettings`.
        components: name → component (see the module), checkpointed under its name; ``None``
            for one this run has not.
        evaluate: ``evaluate(frames) -> summary`` (:func:`~smile_marl.algos.episodes.summary`):
            the deterministic evaluation of the current policy.
        metadata: more entries for every checkpoint (plain values), after ``env_id``,
            ``method`` and ``config``.

    Attributes:
        iteration, frames, elapsed: iterations done, frames collected, seconds spent (the
            checkpoint's counters).
        resumed: this run took up a checkpoint.
        logger, evals: the run's :class:`~smile_marl.runs.metrics.MetricLogger` and
            :class:`~smile_marl.runs.metrics.EvalLog`.
    """

    def __init__(
        self,
        opened: Any,
        s: Any,
        *,
        components: Mapping[str, Stateful | None],
        evaluate: Callable[[int], dict[str, Any]],
        metadata: Mapping[str, Any] | None = None,
    ) -> None:
        from smile_marl.runs.metrics import EvalLog

        clash = set(components) & {*_COUNTERS, "env_id", "method", "config", *(metadata or {})}
        if clash:
            raise ValueError(f"run skeleton: component names {sorted(clash)} are taken")
        self.opened, self.s = opened, s
        self.components = dict(components)
        self.metadata = dict(metadata or {})
        self._evaluate = evaluate
        self.iteration, self.frames, self.elapsed = 0, 0, 0.0
        ck = opened.checkpoint
        self.resumed = ck is not None
        if ck is not None:
            self._load(ck)
        self.evals = EvalLog(
            opened.run_dir,
            s.eval_every,
            resume_from=self.iteration if self.resumed else None,
            guard=opened.lock.check,
        )
        if not self.resumed:
            self.checkpoint()  # the run can resume from its first moment: never a bare dir
        elif opened.extends:  # the extension's first checkpoint: the finished budget steps aside
            self.checkpoint()
            opened.begin_extension()
        self.logger = opened.open_logger(
            s, resume_from=self.iteration if self.resumed else None, extra=s.metrics
        )

    def _load(self, ck: dict[str, Any]) -> None:
        missing = [n for n, c in self.components.items() if c is not None and n not in ck]
        if missing:
            raise ValueError(
                f"checkpoint {str(self.opened.checkpoint_path)!r}: no state for {missing}; it "
                "was written by another learning rule or smile_marl version (resume it with the "
                "version that started it, or start afresh with overwrite=true)"
            )
        where = f"checkpoint {printable(str(self.opened.checkpoint_path))!r}"
        counters = {
            "iteration": ck.get("iteration"),
            "frames": ck.get("frames"),
            "elapsed": ck.get("elapsed"),
        }
        for key, value in counters.items():
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            whole = isinstance(value, int) or key == "elapsed"
            if not (number and whole and 0 <= value < float("inf")):
                raise ValueError(
                    f"{where}: {key} must be a {'number' if key == 'elapsed' else 'whole number'}"
                    f" >= 0, got {printable(repr(value))}"
                )
        for name, component in self.components.items():
            if component is None or ck[name] is None:
                continue
            try:
                component.load_state_dict(ck[name])
            except Exception as err:  # noqa: BLE001 - a state of the wrong shape, type or dtype
                raise ValueError(
                    f"{where}: its {name!r} state does not fit this run "
                    f"({first_line(err, kind=True)}); nothing was written"
                ) from None
        self.iteration, self.frames, self.elapsed = (
            counters["iteration"], counters["frames"], counters["elapsed"]
        )  # fmt: skip

    def checkpoint(self) -> None:
        """Save every component's state and the counters, atomically."""
        from smile_marl.runs.checkpoint import save_checkpoint

        self.opened.lock.check()  # a run taken over by another host writes nothing more
        state: dict[str, Any] = {
            "iteration": self.iteration,
            "frames": self.frames,
            "elapsed": self.elapsed,
        }
        for name, component in self.components.items():
            state[name] = None if component is None else component.state_dict()
        s = self.s
        state.update(env_id=s.env_id, method=s.method, config=self.opened.resolved)
        state.update(self.metadata)
        save_checkpoint(state, self.opened.checkpoint_path, guard=self.opened.lock.check)

    def evaluate(self) -> dict[str, Any]:
        """The current policy's deterministic evaluation at :attr:`frames`."""
        return self._evaluate(self.frames)

    def end_iteration(
        self,
        row: dict[str, Any],
        *,
        frames: int,
        seconds: float,
        last: bool,
        sps: float,
        last_return: float | None,
        iterations: int,
    ) -> float | None:
        """Close one iteration that took the run to ``frames`` in ``seconds``: evaluate if one
        is due (:meth:`~smile_marl.runs.metrics.EvalLog.due`; ``last``: the run's last
        iteration, whose evaluation is the final one), log ``row`` (metrics of
        :data:`~smile_marl.runs.metrics.METRICS`; the skeleton adds ``iteration``,
        ``frames``, ``time`` and ``eval/return_mean``), print progress (``iterations``: the
        run's expected total, ``last_return``: the latest training return) and checkpoint
        every ``checkpoint_every`` iterations and at the last. Returns the evaluation's mean,
        if one ran."""
        from smile_marl.runs import metrics as metric_log

        s = self.s
        self.opened.lock.check()  # before this iteration's rows (see checkpoint)
        before = self.frames
        self.iteration += 1
        self.frames = frames
        self.elapsed += seconds
        eval_mean = None
        if self.evals.due(before, frames, last=last):
            result = self.evaluate()
            self.evals.record(self.iteration, frames, result, final=last)
            eval_mean = result["mean"]
        out = {"iteration": self.iteration, "frames": frames, "time": round(self.elapsed, 3)}
        self.logger.log({**out, **row, "eval/return_mean": eval_mean})
        if s.progress:
            metric_log.print_progress(self.iteration, iterations, frames, sps, last_return)
        if self.iteration % s.checkpoint_every == 0 or last:
            self.checkpoint()
        return eval_mean

    def finish(self) -> dict[str, Any]:
        """End the run: the final evaluation (the last iteration's, if it ran at these frames),
        ``eval.json``, the logger closed, ``learning_curve.png``; returns the final summary."""
        from smile_marl.runs.results import finish_run

        if self.s.progress:
            sys.stderr.write("\n")
        result = self.evals.final(self.frames, self.evaluate)
        self.opened.lock.check()
        return finish_run(
            self.opened.run_dir, result, self.logger, self.evals, iteration=self.iteration,
            guard=self.opened.lock.check,
        )  # fmt: skip
