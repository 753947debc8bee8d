"""Experience replay for the off-policy rules: TorchRL's ``ReplayBuffer``, checkpointed without
pickle.

:class:`Replay` is a ``torchrl.data.ReplayBuffer`` over a ``LazyTensorStorage`` (preallocated on
the first ``extend``), sampled uniformly with replacement (``RandomSampler``) with the run's own
``torch.Generator``, and written round robin. It is a run-skeleton component
(:class:`~smile_marl.algos.skeleton.RunSkeleton`): its ``state_dict()`` writes the rows added
since the last checkpoint into the run dir as a chunk of raw arrays and JSON
(:mod:`smile_marl.runs.replay_files`) and returns a small index (the layout, the rows ever
added, the chunks that hold the rows still in the buffer); ``load_state_dict`` reads those chunks
back with the checkpoint's safety and refills the buffer so that its storage, its writer's
cursor and its length are those of the buffer that was saved: a resumed run samples the same
batches as an unbroken one (the generator is the run's ``TorchGenerator`` component, saved with
the checkpoint).

TorchRL's own ``ReplayBuffer.dumps``/``loads`` is not used: ``loads`` unpickles a file of the
folder (``prefetch.pkl``) when it exists and follows whatever the folder's names point to, and
``dumps`` rewrites the whole storage in place, so a kill in the middle leaves neither buffer.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from smile_marl.runs.replay_files import FORMAT, Field, layout_from_plain, read_chunk, write_chunk

__all__ = ["Replay"]

_NP = {"float16": "<f2", "float32": "<f4", "float64": "<f8", "bool": "|b1", "uint8": "|u1"}
_NP |= {"int32": "<i4", "int64": "<i8"}


class Replay:
    """Uniform replay of transitions (TensorDicts of one batch dimension), as a checkpointed
    run component.

    Args:
        capacity: the most rows held (the oldest are overwritten first).
        batch_size: rows per :meth:`sample`.
        generator: the ``torch.Generator`` the sampler draws indices with.
        run_dir: where :meth:`state_dict` writes the rows (``<run_dir>/replay/``); ``None``: a
            buffer that is never checkpointed (its ``state_dict`` raises).
        guard: the run's lease check, run before each file's rename.
    """

    def __init__(
        self,
        capacity: int,
        *,
        batch_size: int,
        generator: Any,
        run_dir: str | Path | None = None,
        guard: Any = None,
    ) -> None:
        from torchrl.data import LazyTensorStorage, RandomSampler, ReplayBuffer

        if capacity < 1:
            raise ValueError(f"replay: capacity must be >= 1, got {capacity}")
        self.capacity, self.batch_size = capacity, batch_size
        self.buffer = ReplayBuffer(
            storage=LazyTensorStorage(capacity),
            sampler=RandomSampler(),
            batch_size=batch_size,
            generator=generator,
        )
        self.run_dir, self.guard = run_dir, guard
        self.layout: tuple[Field, ...] | None = None
        self.added = 0  # rows ever added
        self.saved = 0  # rows up to here are in chunks
        self.chunks: list[dict[str, Any]] = []

    def __len__(self) -> int:
        return len(self.buffer)

    def extend(self, rows: Any) -> None:
        """Add a TensorDict of ``[n]`` transitions (the same keys, dtypes and shapes each
        time)."""
        layout = self._layout_of(rows)
        if self.layout is None:
            self.layout = layout
        elif layout != self.layout:
            raise ValueError(
                f"replay: rows of layout {_describe(layout)}, the buffer holds "
                f"{_describe(self.layout)}"
            )
        self.buffer.extend(rows)
        self.added += int(rows.batch_size[0])

    def sample(self) -> Any:
        """``batch_size`` rows drawn uniformly with replacement (a TensorDict)."""
        return self.buffer.sample()

    def latest(self, rows: int) -> Any:
        """The last ``min(rows, len(self))`` rows added, oldest first (a TensorDict; no random
        draw): what a running estimate such as PODT's graph folds in, as the on-policy loop
        folds the batch it has just collected."""
        import torch

        k = min(int(rows), len(self.buffer))
        if k < 1:
            raise ValueError("replay: latest() of an empty buffer")
        index = torch.arange(self.added - k, self.added) % self.capacity
        return self.buffer.storage[index]

    # -- the checkpoint ---------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Write the rows added since the last call as a chunk; the index of the buffer."""
        import torch

        if self.run_dir is None:
            raise ValueError("replay: a buffer without a run_dir is not checkpointed")
        keep_from = max(0, self.added - self.capacity)  # older rows are overwritten
        start = max(self.saved, keep_from)
        if self.added > start:
            assert self.layout is not None
            index = torch.arange(start, self.added) % self.capacity
            rows = self.buffer.storage[index]
            arrays = [rows.get(f.key).numpy() for f in self.layout]
            self.chunks.append(
                write_chunk(self.run_dir, start, arrays, self.layout, guard=self.guard)
            )
            self.saved = self.added
        self.chunks = [c for c in self.chunks if c["first"] + c["rows"] > keep_from]
        return {
            "format": FORMAT,
            "capacity": self.capacity,
            "added": self.added,
            "layout": None if self.layout is None else [f.to_plain() for f in self.layout],
            "chunks": list(self.chunks),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Refill the (empty) buffer from the chunks ``state`` names; ValueError if any is
        missing, altered or does not fit."""
        import torch
        from tensordict import TensorDict

        where = "replay index"
        if not isinstance(state, dict) or state.get("format") != FORMAT:
            got = state.get("format") if isinstance(state, dict) else type(state).__name__
            raise ValueError(f"{where}: format {got!r}, expected {FORMAT!r}")
        if state.get("capacity") != self.capacity:
            raise ValueError(
                f"{where}: capacity {state.get('capacity')!r}, this run's is {self.capacity}"
            )
        added, chunks = state.get("added"), state.get("chunks")
        if type(added) is not int or added < 0 or not isinstance(chunks, list):
            raise ValueError(f"{where}: malformed (added {added!r})")
        if len(self.buffer):
            raise ValueError(f"{where}: loaded into a buffer that holds rows")
        if added == 0:
            return
        layout = layout_from_plain(state.get("layout"), where=where)
        if self.run_dir is None:
            raise ValueError(f"{where}: a buffer without a run_dir cannot load chunks")
        start = max(0, added - self.capacity)
        at = start
        self.buffer.writer.load_state_dict(
            {"_cursor": start % self.capacity, "_write_count": start}
        )
        for entry in sorted(chunks, key=lambda c: c.get("first", 0) if isinstance(c, dict) else 0):
            first, arrays = read_chunk(self.run_dir, entry, layout, max_rows=self.capacity)
            end = first + arrays[0].shape[0]
            if end <= at:
                continue
            if first > at or end > added:
                raise ValueError(
                    f"{where}: chunk {entry['name']} holds rows {first}..{end - 1}, expected "
                    f"the rows from {at} up to {added - 1}"
                )
            skip = at - first
            fields = {
                f.key: torch.from_numpy(a[skip:]) for f, a in zip(layout, arrays, strict=True)
            }
            self.buffer.extend(TensorDict(fields, batch_size=[end - at]))
            at = end
        if at != added:
            raise ValueError(f"{where}: its chunks end at row {at}, expected {added}")
        self.layout, self.added, self.saved = layout, added, added
        self.chunks = list(chunks)

    @staticmethod
    def _layout_of(rows: Any) -> tuple[Field, ...]:
        fields = []
        for key in rows.keys(include_nested=True, leaves_only=True):
            key = (key,) if isinstance(key, str) else tuple(key)
            value = rows.get(key)
            dtype = _NP.get(str(value.dtype).removeprefix("torch."))
            if dtype is None:
                raise ValueError(f"replay: field {'/'.join(key)} has dtype {value.dtype}")
            fields.append(Field(key, dtype, tuple(value.shape[1:])))
        return tuple(sorted(fields, key=lambda f: f.key))


def _describe(layout: tuple[Field, ...]) -> str:
    return ", ".join(f"{'/'.join(f.key)} {f.dtype}{list(f.shape)}" for f in layout)
