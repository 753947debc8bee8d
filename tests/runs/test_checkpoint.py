"""Checkpoints load with weights_only=True: the codec round-trips bit for bit, a crafted pickle
never runs, old (format 1) checkpoints are refused and convertible."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest
import torch

from smile_marl.runs import checkpoint as C

pytestmark = pytest.mark.torchrl


class Payload:
    """Unpickling this runs ``exec``: it writes ``marker``."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (exec, (f"open({str(self.marker)!r}, 'w').write('pwned')",))


def plant_payload(path: Path, marker: Path) -> None:
    """Replace ``path`` with a checkpoint whose unpickling would write ``marker``."""
    torch.save({"format": C.FORMAT, "policy": Payload(marker), "iteration": 1}, path)


def _state() -> dict:
    from tensordict import TensorDict

    rng = np.random.default_rng(7)
    rng.standard_normal(3)
    np.random.seed(3)  # noqa: NPY002 - the global MT19937 state: a uint32 array in a tuple
    return {
        "arrays": {
            dt: (np.arange(6).reshape(2, 3) * 1.5).astype(dt)
            for dt in ("float64", "float32", "int64", "int32", "uint32", "uint8", "bool")
        },
        "strided": np.arange(10.0)[::3],
        "scalar": np.float64(1) / 3,
        "pcg64": rng.bit_generator.state,  # 128-bit ints
        "mt19937": np.random.get_state(),  # noqa: NPY002
        "python": random.getstate(),
        "td": TensorDict(
            {"a": torch.arange(4), "n": TensorDict({"x": torch.ones(4, 2)}, batch_size=[4, 2])},
            batch_size=[4],
        ),
        "tensor": torch.randn(3, dtype=torch.float64),
        "plain": [1, 2.5, "x", None, True, (1, 2)],
    }


def test_round_trip_is_bit_for_bit(tmp_path: Path) -> None:
    state = _state()
    path = tmp_path / "ck.pt"
    C.save_checkpoint(state, path)
    back = C.load_checkpoint(path)
    for dt, a in state["arrays"].items():
        b = back["arrays"][dt]
        assert b.dtype == a.dtype and b.shape == a.shape and b.tobytes() == a.tobytes(), dt
    assert np.array_equal(back["strided"], state["strided"])
    assert back["scalar"] == state["scalar"] and isinstance(back["scalar"], float)
    assert back["pcg64"] == state["pcg64"]
    g = np.random.default_rng()
    g.bit_generator.state = back["pcg64"]
    ref = np.random.default_rng(7)
    ref.standard_normal(3)
    assert g.standard_normal() == ref.standard_normal()  # the stream goes on where it was
    kind, keys, *_ = back["mt19937"]
    assert kind == "MT19937" and keys.dtype == np.uint32
    np.random.set_state(back["mt19937"])  # noqa: NPY002
    x = np.random.random()  # noqa: NPY002
    np.random.set_state(state["mt19937"])  # noqa: NPY002
    assert x == np.random.random()  # noqa: NPY002
    assert back["python"] == state["python"]
    assert (back["td"] == state["td"]).all() and back["td"]["n"].batch_size == (4, 2)
    assert torch.equal(back["tensor"], state["tensor"])
    assert back["plain"] == state["plain"]
    # the file itself needs no allow-list: a plain weights_only load reads it
    assert torch.load(path, weights_only=True)["format"] == C.FORMAT


def test_a_crafted_pickle_is_refused_and_never_runs(tmp_path: Path) -> None:
    marker, path = tmp_path / "pwned", tmp_path / "checkpoint.pt"
    plant_payload(path, marker)
    with pytest.raises(ValueError) as err:
        C.load_checkpoint(path)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg and "refused by the safe load" in msg
    assert "exec" in msg
    assert not marker.exists() and path.exists()


def test_garbage_and_foreign_files(tmp_path: Path) -> None:
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint at all")
    with pytest.raises(ValueError, match=r"junk\.pt.*refused by the safe load"):
        C.load_checkpoint(junk)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(2)}, other)
    with pytest.raises(ValueError, match="not a smile_marl checkpoint"):
        C.load_checkpoint(other)
    with pytest.raises(ValueError, match="no such file"):
        C.load_checkpoint(tmp_path / "missing.pt")
    with pytest.raises(ValueError, match="object array"):
        C.save_checkpoint({"a": np.array([object()])}, tmp_path / "x.pt")


def test_format_1_checkpoints_are_refused_naming_the_converter_of_0_1(tmp_path: Path) -> None:
    """Format 1 (before 0.1.0): numpy arrays, numpy scalars and TensorDicts pickled; never read,
    the message names 0.1's converter."""
    from tensordict import TensorDict

    state = _state()
    old = {
        "iteration": 3,
        "engine": {"rows": state["arrays"]["float64"], "steps": state["arrays"]["int64"]},
        "scaler": {"mean": state["scalar"], "returns": np.zeros(4)},
        "carrier": TensorDict({"a": torch.arange(4)}, batch_size=[4]),
    }
    path = tmp_path / "checkpoint.pt"
    torch.save(old, path)
    before = path.read_bytes()
    with pytest.raises(ValueError) as err:
        C.load_checkpoint(path)
    msg = str(err.value)
    assert "\n" not in msg and "format 1" in msg and "smile-marl==0.1.*" in msg
    assert f"python -m smile_marl.algos.checkpoint upgrade {path}" in msg
    assert path.read_bytes() == before


def test_a_plain_pickle_payload_is_refused_in_one_line_without_torchs_warning(
    tmp_path: Path,
) -> None:
    """A payload written by ``pickle.dump`` (protocol 5, not torch's 2): the same refusal, and
    torch's protocol warning is not printed above it."""
    import pickle
    import warnings

    marker, path = tmp_path / "pwned", tmp_path / "checkpoint.pt"
    path.write_bytes(pickle.dumps({"policy": Payload(marker)}, protocol=pickle.HIGHEST_PROTOCOL))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(ValueError, match="refused by the safe load"):
            C.load_checkpoint(path)
    assert [str(w.message) for w in caught] == []
    assert not marker.exists()
