"""``collector=ray``: collection on Ray workers, learning in the trainer.

The settings' errors need no Ray; the rest runs on a local Ray of 2 CPUs (CI installs the
``ray`` extra): the batch's layout and normalisation, workers that collect different episodes, a
run that trains, repeats itself and resumes.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import torch

from smile_marl.algos import train
from smile_marl.algos.build import make_training_env
from smile_marl.algos.config import derive

pytestmark = pytest.mark.torchrl

WALL = {"time", "charts/SPS", "time/collect", "time/update"}


def _rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "metrics.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in WALL} for r in csv.DictReader(f)]


def test_collector_settings_errors_name_the_key(tiny_cfg) -> None:
    s = derive(tiny_cfg("env=hopper"))
    assert s.collector.name == "local" and s.collector.workers == 1
    cases = [
        (("collector=ray", "collector.workers=3"), "algo.num_envs: expected a multiple of "
         "collector.workers=3"),
        (("collector=ray", "collector.workers=0"), "collector.workers: expected an int >= 1"),
        (("collector=ray", "collector.address=''"), "collector.address: expected null"),
        (("collector=ray", "algo=cem", "env.view=robot", "doi=none"),
         "collector: expected local with algo.loss=cem"),
        (("collector.name=mpi",), "collector.name: expected one of ['local', 'ray']"),
    ]  # fmt: skip
    for overrides, needle in cases:
        with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
            derive(tiny_cfg("env=hopper", *overrides))


ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.mark.integration
@pytest.mark.slow
def test_the_batch_is_the_local_layout_with_next_normalised_as_root(tiny_cfg, local_ray) -> None:
    from smile_marl.algos.build import base_env, build_modules
    from smile_marl.algos.collectors import RayCollection

    s = derive(tiny_cfg("env=hopper", "doi=none", "collector=ray", "env.max_cycles=1000"))
    env = make_training_env(s)
    policy = build_modules(s, env).policy
    remote = RayCollection(s, env, policy, start_frames=0)
    try:
        counts = []
        for _ in range(2):
            before = env.transform.state_dict()["count_0"].clone()
            batch = remote.next_batch()
            counts.append(float(env.transform.state_dict()["count_0"] - before))
            assert tuple(batch.shape) == (s.num_envs, s.frames_per_batch // s.num_envs)
            G = base_env(env).group
            obs, nxt = batch[G, "observation"], batch["next", G, "observation"]
            # step t+1 starts where step t ended (unless it ended the episode), normalised by
            # the same statistics
            going = ~batch["next", "done"][:, :-1, 0]
            assert going.sum() > going.numel() // 2
            assert torch.equal(obs[:, 1:][going], nxt[:, :-1][going])
            assert obs.abs().max() <= 10.0
        assert counts == [s.frames_per_batch] * 2  # every raw next observation taken in
        # the two workers' robots (0-1 and 2-3) run different episodes
        assert not torch.equal(batch[G, "observation"][0], batch[G, "observation"][2])
    finally:
        remote.close()


@pytest.mark.integration
@pytest.mark.slow
def test_a_ray_run_trains_repeats_itself_and_resumes(tiny_cfg, tmp_path, local_ray) -> None:
    over = ("env=hopper", "collector=ray", "algo.eval.episodes=1")
    a = train.run(tiny_cfg(*over, "total_frames=1536", run_dir=tmp_path / "a"))
    b = train.run(tiny_cfg(*over, "total_frames=1536", run_dir=tmp_path / "b"))
    assert a["mean"] == b["mean"] and _rows(tmp_path / "a") == _rows(tmp_path / "b")
    rows = _rows(tmp_path / "a")
    assert [r["iteration"] for r in rows] == ["1", "2", "3"]
    assert all(r["doi/row_entropy"] and r["losses/approx_kl"] for r in rows)
    # the resume takes up the trainer's state and starts its workers on fresh seeds
    c = train.run(tiny_cfg(*over, "total_frames=2560", "resume=true", run_dir=tmp_path / "a"))
    rows = _rows(tmp_path / "a")
    assert [r["iteration"] for r in rows] == ["1", "2", "3", "4", "5"]
    assert json.loads((tmp_path / "a" / "eval.json").read_text())["frames"] == 2560
    assert c["frames"] == 2560
    with pytest.raises(ValueError, match=r"collector.name: 'ray' -> 'local'"):
        train.run(tiny_cfg("env=hopper", "algo.eval.episodes=1", "total_frames=3072",
                           "resume=true", run_dir=tmp_path / "a"))  # fmt: skip
    with pytest.raises(ValueError, match=r"collector.workers: 2 -> 4"):
        train.run(tiny_cfg(*over, "collector.workers=4", "total_frames=3072", "resume=true",
                           run_dir=tmp_path / "a"))  # fmt: skip
