"""Replay: TorchRL's buffer, saved as raw arrays and JSON, restored to the same samples; every
crafted file refused in one line, nothing ever unpickled."""

from __future__ import annotations

import json
import os
import pickle
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
from tensordict import TensorDict  # noqa: E402

from smile_marl.algos.replay import Replay  # noqa: E402
from smile_marl.runs.replay_files import FOLDER  # noqa: E402

pytestmark = pytest.mark.torchrl


def _rows(gen: torch.Generator, n: int) -> TensorDict:
    term = torch.rand(n, 1, generator=gen) < 0.3
    return TensorDict(
        {
            "observation": torch.randn(n, 3, generator=gen),
            "action": torch.rand(n, 2, generator=gen).double(),
            ("next", "observation"): torch.randn(n, 3, generator=gen),
            ("next", "reward"): torch.randn(n, 1, generator=gen),
            ("next", "terminated"): term,
            ("next", "done"): term,
        },
        batch_size=[n],
    )


def _filled(run_dir: Path | None, capacity: int, batches: int, *, every: int = 2):
    """A buffer given ``batches`` batches of 3 rows, checkpointed every ``every``: the buffer,
    the last checkpoint's index, and the generators' states then."""
    sampler, source = torch.Generator().manual_seed(0), torch.Generator().manual_seed(5)
    buf = Replay(capacity, batch_size=4, generator=sampler, run_dir=run_dir)
    saved = None
    for i in range(batches):
        buf.extend(_rows(source, 3))
        if run_dir is not None and i % every == every - 1:
            saved = (buf.state_dict(), sampler.get_state(), source.get_state(), buf.added)
        if len(buf) >= 4:
            buf.sample()  # sampling moves the generator, as training does
    return buf, saved


@pytest.mark.parametrize(("capacity", "batches"), [(100, 8), (20, 13), (9, 10), (3, 9)])
def test_a_restored_buffer_samples_what_the_saved_one_did(tmp_path: Path, capacity, batches):
    """Below, at and past the capacity (the ring has wrapped: only the newest rows are read
    back, and the writer's cursor is where it was)."""
    _, (index, sampler_state, source_state, added) = _filled(tmp_path, capacity, batches)
    json.dumps(index)  # the checkpoint's part is plain data
    sampler = torch.Generator()
    sampler.set_state(sampler_state)
    restored = Replay(capacity, batch_size=4, generator=sampler, run_dir=tmp_path)
    restored.load_state_dict(index)

    # the same buffer, unbroken up to that checkpoint
    ref_sampler, ref_source = torch.Generator().manual_seed(0), torch.Generator().manual_seed(5)
    ref = Replay(capacity, batch_size=4, generator=ref_sampler)
    while ref.added < added:
        ref.extend(_rows(ref_source, 3))
    ref_sampler.set_state(sampler_state)  # the checkpoint came before that batch's sample
    assert len(restored) == len(ref) == min(capacity, added)
    assert restored.buffer.writer.state_dict() == ref.buffer.writer.state_dict()
    n = len(ref)
    assert (restored.buffer.storage[torch.arange(n)] == ref.buffer.storage[torch.arange(n)]).all()
    source = torch.Generator()
    source.set_state(source_state)
    for _ in range(6):  # and they go on the same
        restored.extend(_rows(source, 3))
        ref.extend(_rows(ref_source, 3))
        assert (restored.sample() == ref.sample()).all()


def test_only_new_rows_are_written_and_the_index_names_what_is_still_held(tmp_path: Path):
    buf, _ = _filled(tmp_path, 9, 10, every=2)  # 30 rows, a checkpoint every 6
    index = buf.state_dict()
    firsts = [(c["first"], c["rows"]) for c in index["chunks"]]
    assert firsts == [(18, 6), (24, 6)]  # rows 21..29 are held: older chunks are not needed
    chunks = sorted(p.name for p in (tmp_path / FOLDER).iterdir())
    assert len(chunks) == 2 * 5  # every chunk written stays (a .bin and a .json each)
    assert buf.state_dict()["chunks"] == index["chunks"]  # nothing new: nothing written
    assert len(list((tmp_path / FOLDER).iterdir())) == 10
    meta = json.loads((tmp_path / FOLDER / f"{index['chunks'][-1]['name']}.json").read_text())
    assert meta["rows"] == 6 and meta["bytes"] == 6 * (4 * 3 + 8 * 2 + 4 * 3 + 4 + 1 + 1)
    assert [f["key"] for f in meta["layout"]][:2] == [["action"], ["next", "done"]]


def test_rows_of_another_layout_are_refused_and_not_added(tmp_path: Path) -> None:
    buf, _ = _filled(None, 10, 2)
    bad = _rows(torch.Generator().manual_seed(1), 2)
    bad["observation"] = torch.zeros(2, 4)
    with pytest.raises(ValueError, match=r"replay: rows of layout .*observation <f4\[4\]"):
        buf.extend(bad)
    assert len(buf) == 6 and buf.added == 6


def _saved(tmp_path: Path) -> tuple[dict, Path]:
    buf, _ = _filled(tmp_path, 50, 4)
    index = buf.state_dict()
    return index, tmp_path / FOLDER / index["chunks"][0]["name"]


def _load(tmp_path: Path, index: dict) -> Replay:
    buf = Replay(50, batch_size=4, generator=torch.Generator(), run_dir=tmp_path)
    buf.load_state_dict(index)
    return buf


def _refused(tmp_path: Path, index: dict, *needles: str) -> None:
    with pytest.raises(ValueError) as err:
        _load(tmp_path, index)
    msg = str(err.value)
    assert "\n" not in msg and all(n in msg for n in needles), msg


def test_crafted_chunks_are_refused_in_one_line(tmp_path: Path) -> None:
    index, chunk = _saved(tmp_path)
    assert len(_load(tmp_path, index)) == 12
    bin_, meta = chunk.with_suffix(".bin"), chunk.with_suffix(".json")
    good_bin, good_meta = bin_.read_bytes(), meta.read_text()

    flipped = bytearray(good_bin)
    flipped[7] ^= 1
    bin_.write_bytes(bytes(flipped))
    _refused(tmp_path, index, chunk.name, "SHA-256 does not match")

    bin_.write_bytes(good_bin + b"\0" * 8)  # more than the index says: not read
    _refused(tmp_path, index, "larger than", "not read")
    bin_.write_bytes(good_bin[:-3])
    _refused(tmp_path, index, "bytes, expected")
    bin_.write_bytes(good_bin)

    meta.write_text(good_meta.replace('"rows": 6', '"rows": 7'))
    _refused(tmp_path, index, "does not match the checkpoint (rows)")
    meta.write_text("{not json")
    _refused(tmp_path, index, "not JSON")
    meta.write_text(good_meta)

    bin_.unlink()
    _refused(tmp_path, index, "missing (the checkpoint names it)")
    outside = tmp_path / "elsewhere.bin"
    outside.write_bytes(good_bin)
    bin_.symlink_to(outside)
    _refused(tmp_path, index, "a symbolic link (not followed)")
    bin_.unlink()
    os.mkfifo(bin_)  # a FIFO would hang a plain open: refused without waiting
    _refused(tmp_path, index, "FIFO")
    bin_.unlink()
    bin_.write_bytes(good_bin)
    assert len(_load(tmp_path, index)) == 12


def test_a_crafted_index_is_refused_in_one_line(tmp_path: Path) -> None:
    index, _ = _saved(tmp_path)
    cases = [
        ({"format": "torchrl"}, ["format 'torchrl'"]),
        ({"capacity": 51}, ["capacity 51, this run's is 50"]),
        ({"chunks": [{**index["chunks"][0], "name": "../../x"}]}, ["malformed chunk entry"]),
        ({"chunks": [{**index["chunks"][0], "rows": 10**9}]}, ["malformed chunk entry"]),
        ({"chunks": index["chunks"][1:]}, ["holds rows 6..11, expected the rows from 0"]),
        ({"added": 13}, ["its chunks end at row 12, expected 13"]),
        ({"layout": [{"key": ["o"], "dtype": "|O", "shape": [1]}]}, ["dtype '|O'"]),
        ({"layout": [{"key": ["__class__", "x"], "dtype": "<f4", "shape": [-1]}]}, ["shape"]),
    ]
    for change, needles in cases:
        _refused(tmp_path, {**index, **change}, *needles)


def test_a_planted_pickle_is_never_loaded(tmp_path: Path) -> None:
    """TorchRL's own ``loads`` unpickles ``prefetch.pkl`` when a folder has one; ours reads
    only the chunks the index names."""
    index, _ = _saved(tmp_path)
    ran = tmp_path / "ran"

    class Payload:
        def __reduce__(self):
            return (open, (str(ran), "w"))

    for name in ("prefetch.pkl", "transform.t", "buffer_metadata.json"):
        (tmp_path / FOLDER / name).write_bytes(pickle.dumps(Payload()))
    assert len(_load(tmp_path, index)) == 12
    assert not ran.exists()


def test_a_planted_replay_folder_symlink_is_refused_and_nothing_written_through(
    tmp_path: Path,
) -> None:
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / FOLDER).symlink_to(elsewhere)
    buf = Replay(10, batch_size=2, generator=torch.Generator(), run_dir=run_dir)
    buf.extend(_rows(torch.Generator().manual_seed(0), 3))
    with pytest.raises(OSError, match="symbolic link"):
        buf.state_dict()
    assert list(elsewhere.iterdir()) == []
