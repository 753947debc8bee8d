"""smile-train: smoke runs of every method, run-dir contents, resume after a kill, the CLI."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from smile_marl.algos import train
from smile_marl.runs import metrics as metric_log
from smile_marl.runs.checkpoint import load_checkpoint, save_checkpoint
from smile_marl.runs.metrics import METRICS
from tests.runs.helpers import smile_train_here

pytestmark = pytest.mark.torchrl


def _rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.integration
@pytest.mark.parametrize("doi", ["none", "full", "physical", "attention", "podt", "apodt"])
def test_every_method_trains_and_writes_its_run_dir(doi: str, tiny_cfg, tmp_path) -> None:
    cfg = tiny_cfg(f"doi={doi}", "env=hopper")
    summary = train.run(cfg)
    run_dir = tmp_path / "run"
    for name in ("config.yaml", "metrics.csv", "checkpoint.pt", "eval.json", "learning_curve.png"):
        assert (run_dir / name).exists(), name
    rows = _rows(run_dir)
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3]
    assert [int(r["frames"]) for r in rows] == [512, 1024, 1536]
    assert list(rows[0]) == list(METRICS)
    for r in rows:
        for key in (
            "charts/SPS",
            "losses/policy_loss",
            "losses/value_loss",
            "losses/approx_kl",
            "losses/clipfrac",
            "losses/entropy",
            "doi/row_entropy",
            "doi/links",
        ):
            assert r[key] != "" and float(r[key]) == float(r[key]), key  # present and not NaN
    assert any(r["charts/episodic_return"] for r in rows)  # hopper episodes end quickly
    if doi in ("podt", "apodt"):
        assert all(float(r["doi/prediction_error"]) > 0 for r in rows)
    if doi == "apodt":
        assert all(float(r["doi/alignment_loss"]) >= 0 for r in rows)
    ev = json.loads((run_dir / "eval.json").read_text())
    assert ev == summary and len(ev["returns"]) == 2 and ev["frames"] == 1536
    assert ev["std"] >= 0 and min(ev["returns"]) <= ev["mean"] <= max(ev["returns"])


@pytest.mark.integration
def test_centralized_critic_mappo(tiny_cfg, tmp_path) -> None:
    """MAPPO's critic reads the whole robot's state (HalfCheetah's 17 numbers); IPPO's, each
    agent's own observation (its joint's 2 and the global 5)."""

    def first_layer(run_dir: Path) -> tuple[int, ...]:
        critic = load_checkpoint(run_dir / "checkpoint.pt")["critic"]
        return tuple(next(v for k, v in critic.items() if k.endswith("weight")).shape)

    summary = train.run(tiny_cfg("doi=none", "algo.model.critic=centralized"))
    assert summary["method"] == "none"
    central = first_layer(tmp_path / "run")
    train.run(tiny_cfg("doi=none", run_dir=tmp_path / "ippo"))
    own = first_layer(tmp_path / "ippo")
    assert central[-2] == 17 and own[-2] == 7, (central, own)


@pytest.mark.integration
def test_apodt_with_the_matched_gradient_scale_trains(tiny_cfg, tmp_path) -> None:
    summary = train.run(tiny_cfg("doi=apodt", "doi.kwargs.scale=matched"))
    assert summary["method"] == "apodt" and math.isfinite(summary["mean"])
    rows = _rows(tmp_path / "run")
    assert all(float(r["doi/alignment_loss"]) >= 0 for r in rows)  # eq. 5 ran, two-pass


@pytest.mark.integration
def test_resume_after_a_kill_equals_an_unbroken_run(tiny_cfg, tmp_path, monkeypatch) -> None:
    unbroken = train.run(tiny_cfg("doi=apodt", "env=hopper", run_dir=tmp_path / "a"))

    real = metric_log.print_progress

    def killed_at_third(it, *args, **kwargs):
        real(it, *args, **kwargs)
        if it == 3:  # iteration 3 logged, not yet checkpointed: a kill in the middle of it
            raise KeyboardInterrupt

    cfg_b = tiny_cfg("doi=apodt", "env=hopper", "total_frames=2560", run_dir=tmp_path / "b")
    cfg_a = tiny_cfg("doi=apodt", "env=hopper", "total_frames=2560", run_dir=tmp_path / "c")
    unbroken = train.run(cfg_a)
    monkeypatch.setattr(metric_log, "print_progress", killed_at_third)
    with pytest.raises(KeyboardInterrupt):
        train.run(cfg_b)
    assert load_checkpoint(tmp_path / "b" / "checkpoint.pt")["iteration"] == 2
    monkeypatch.setattr(metric_log, "print_progress", real)
    resumed = train.run(
        tiny_cfg(
            "doi=apodt", "env=hopper", "total_frames=2560", "resume=true", run_dir=tmp_path / "b"
        )
    )
    assert resumed == unbroken  # the final evaluation, to the last digit
    skip = {"time", "charts/SPS", "time/collect", "time/update"}
    a, b = _rows(tmp_path / "c"), _rows(tmp_path / "b")
    assert len(a) == len(b) == 5
    for ra, rb in zip(a, b):
        assert {k: v for k, v in ra.items() if k not in skip} == {
            k: v for k, v in rb.items() if k not in skip
        }


@pytest.mark.integration
def test_refuses_to_overwrite_and_to_resume_nothing(tiny_cfg, tmp_path) -> None:
    train.run(tiny_cfg("doi=none", "total_frames=512"))
    with pytest.raises(ValueError, match=r"already holds a run \(config.yaml, metrics.csv"):
        train.run(tiny_cfg("doi=none", "total_frames=512"))
    with pytest.raises(ValueError, match="no checkpoint"):
        train.run(tiny_cfg("doi=none", "resume=true", run_dir=tmp_path / "empty"))


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """The ``smile-train`` console script, in this process (``test_module_entry_point`` starts
    one of its own)."""
    return smile_train_here(*args, cwd=cwd, env={"HYDRA_FULL_ERROR": "0"})


def test_cli_help_and_cfg_job_from_outside_the_repository(tmp_path) -> None:
    out = _cli("--help", cwd=tmp_path)
    assert out.returncode == 0 and "doi" in out.stdout and "env" in out.stdout
    out = _cli("--cfg", "job", "doi=podt", "env=walker2d", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "method: podt" in out.stdout and "smile/Walker2dJoints-v0" in out.stdout


@pytest.mark.integration
def test_module_entry_point(tmp_path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "smile_marl.algos.train", "--cfg", "job"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0 and "total_frames" in out.stdout


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ("env=cheetah", "Could not find 'env/cheetah'"),
        ("doi=attn", "Could not find 'doi/attn'"),
        ("logger=mlflow", "Could not find 'logger/mlflow'"),
        ("total_frames=-5", "config total_frames: expected an int >= 1"),
        (
            "algo.minibatch_size=100000",
            "config algo.minibatch_size: expected <= algo.frames_per_batch",
        ),
        ("algo.frames_per_batch=4095", "a multiple of algo.num_envs"),
        ("doi.kwargs.top_k=99", r"top_k must be an int in \[0, 5\]"),
        ("device=tpu", r"config device: expected one of \['auto', 'cpu', 'cuda'\]"),
        (
            "algo.learning_rate=1",
            r"config algo\.learning_rate: unknown setting; did you mean algo\.lr\?",
        ),
        ("+algo.epoch=3", r"config algo\.epoch: unknown setting; did you mean algo\.epochs\?"),
        ("algo.model.critic=central", r"algo\.model\.critic: expected one of \['decentralized'"),
        ("doi.kwargs.tua=0.3", r"doi\.kwargs\.tua: unknown setting of doi=apodt; did you mean"),
        ("env.kwargs.foo=1", "To append to your config use +env.kwargs.foo=1"),
        ("seed=[1", "no viable alternative"),
    ],
)
def test_bad_config_is_one_clear_error_before_any_work(override: str, match: str, tmp_path) -> None:
    out = _cli(override, f"run_dir={tmp_path / 'r'}", cwd=tmp_path)
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr[-2000:]
    assert len([ln for ln in out.stderr.splitlines() if ln.startswith("smile-train:")]) == 1
    assert match.replace("\\", "") in out.stderr or __import__("re").search(match, out.stderr), (
        out.stderr[-2000:]
    )
    assert not (tmp_path / "r").exists()  # nothing started
    # Nothing is left in the cwd: no Hydra log, and no MUJOCO_LOG.TXT (MuJoCo's notice that
    # Gymnasium's assets use `settotalmass` is not printed or logged for the shipped robots).
    assert [p.name for p in tmp_path.iterdir()] == []


@pytest.mark.integration
def test_single_agent_ppo_baseline_in_the_robot_view(tiny_cfg) -> None:
    summary = train.run(tiny_cfg("env=hopper", "env.view=robot", "doi=none"))
    assert summary["method"] == "ppo" and summary["view"] == "robot"


def test_robot_view_refuses_coordination(tiny_cfg) -> None:
    from smile_marl.algos.config import derive

    with pytest.raises(ValueError, match=r"config doi: expected none with env\.view=robot"):
        derive(tiny_cfg("env.view=robot", "doi=apodt"))


@pytest.mark.integration
@pytest.mark.parametrize("algo", ["a2c", "reinforce"])
def test_a2c_and_reinforce_baselines(tiny_cfg, algo: str) -> None:
    """The paper's AC and REINFORCE baselines: TorchRL's losses on the single-agent robot view."""
    cfg = tiny_cfg(
        "env=hopper",
        "env.view=robot",
        "doi=none",
        f"algo={algo}",
        "algo.frames_per_batch=256",
        "algo.minibatch_size=256",
        "algo.checkpoint_every=1",
        "total_frames=3072",  # a few thousand frames
    )
    summary = train.run(cfg)
    assert summary["method"] == summary["loss"] == algo
    rows = list(csv.DictReader(open(Path(cfg.run_dir) / "metrics.csv")))
    assert len(rows) == 12 and rows[-1]["frames"] == "3072"
    assert all(float(r["losses/value_loss"]) >= 0 for r in rows)
    assert all(r["losses/clipfrac"] == "" and r["losses/approx_kl"] == "" for r in rows)
    assert math.isfinite(float(rows[-1]["losses/policy_loss"]))


@pytest.mark.integration
def test_unknown_loss_is_a_config_error(tiny_cfg, tmp_path) -> None:
    with pytest.raises(ValueError, match=r"config algo\.loss: expected one of \['ppo', 'a2c'"):
        train.run(tiny_cfg("algo.loss=no_such_rule"))
    assert not (tmp_path / "run").exists()  # refused before the run dir was made


def _cem_cfg(tiny_cfg, run_dir, **kw):
    return tiny_cfg(
        "env=hopper",
        "env.view=robot",
        "doi=none",
        "algo=cem",
        "algo.cem.population=4",
        "total_frames=2400",
        *[f"{k}={v}" for k, v in kw.items()],
        run_dir=run_dir,
    )


@pytest.mark.integration
def test_cem_baseline_and_exact_resume(tiny_cfg, tmp_path, monkeypatch) -> None:
    from smile_marl.algos import cem

    full = train.run(_cem_cfg(tiny_cfg, tmp_path / "full"))
    assert full["method"] == "cem" and full["frames"] >= 600
    rows = list(csv.DictReader(open(tmp_path / "full" / "metrics.csv")))
    assert [int(r["iteration"]) for r in rows] == list(range(1, len(rows) + 1))
    assert all(r["charts/episodes"] == "4" for r in rows)

    real, calls = cem._episodes, {"n": 0}

    def dies_on_third(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt  # a kill after two generations (and their checkpoints)
        return real(*args, **kwargs)

    monkeypatch.setattr(cem, "_episodes", dies_on_third)
    with pytest.raises(KeyboardInterrupt):
        train.run(_cem_cfg(tiny_cfg, tmp_path / "cut"))
    monkeypatch.setattr(cem, "_episodes", real)
    # the same cut, as smile_marl 0.1's CEM wrote it (it counted "generation"s): refused by the
    # resume in one line naming smile-upgrade, which brings it to the same run
    shutil.copytree(tmp_path / "cut", tmp_path / "legacy")
    ck = load_checkpoint(tmp_path / "legacy" / "checkpoint.pt")
    assert ck["iteration"] == 2
    ck["generation"] = ck.pop("iteration")
    save_checkpoint(ck, tmp_path / "legacy" / "checkpoint.pt")
    with pytest.raises(ValueError, match=r"smile_marl 0\.1 \(checkpoint\.pt: CEM's generation"):
        train.run(_cem_cfg(tiny_cfg, tmp_path / "legacy", resume="true"))
    from smile_marl.runs.upgrade import upgrade_run

    assert upgrade_run(tmp_path / "legacy") == ["checkpoint.pt"]
    strip = lambda rs: [(r["frames"], r["charts/episodic_return"]) for r in rs]  # noqa: E731
    for name in ("cut", "legacy"):
        resumed = train.run(_cem_cfg(tiny_cfg, tmp_path / name, resume="true"))
        assert resumed["returns"] == full["returns"] and resumed["frames"] == full["frames"]
        cut = list(csv.DictReader(open(tmp_path / name / "metrics.csv")))
        assert strip(cut) == strip(rows)


@pytest.mark.integration
def test_cem_config_errors(tiny_cfg, tmp_path) -> None:
    with pytest.raises(ValueError, match=r"config env\.view: expected robot with algo=cem"):
        train.run(tiny_cfg("algo=cem", "doi=none", run_dir=tmp_path / "joints"))
    assert not (tmp_path / "joints").exists()
    with pytest.raises(ValueError, match=r"config algo\.cem\.population: expected an int >= 2"):
        train.run(_cem_cfg(tiny_cfg, tmp_path / "r", **{"algo.cem.population": 1}))
    assert not (tmp_path / "r").exists()


def _ddpg_cfg(tiny_cfg, run_dir, **kw):
    small = {
        "algo.ddpg.learning_starts": 100,
        "algo.ddpg.log_every": 125,
        "algo.ddpg.batch_size": 32,
        "algo.ddpg.hidden": "[16]",
        "algo.ddpg.buffer_size": 1000,
        "algo.checkpoint_every": 1,
    }
    return tiny_cfg(
        "env=hopper",
        "env.view=robot",
        "doi=none",
        "algo=ddpg",
        "total_frames=1000",
        "env.max_cycles=100",
        "threads=1",
        *[f"{k}={v}" for k, v in {**small, **kw}.items()],
        run_dir=run_dir,
    )


@pytest.mark.integration
def test_ddpg_baseline_and_resume(tiny_cfg, tmp_path, monkeypatch) -> None:
    from smile_marl.algos.replay import Replay

    full = train.run(_ddpg_cfg(tiny_cfg, tmp_path / "full"))
    assert full["method"] == "ddpg" and full["frames"] == 1000
    rows = list(csv.DictReader(open(tmp_path / "full" / "metrics.csv")))
    assert [int(r["frames"]) for r in rows] == list(range(125, 1001, 125))
    assert rows[0]["losses/value_loss"] != "" and math.isfinite(
        float(rows[-1]["losses/value_loss"])
    )
    # seconds per gradient update, and the rest of the row's time
    upd, col = float(rows[-1]["time/update"]), float(rows[-1]["time/collect"])
    assert 0 < upd < 1 and col > 0

    real, calls = Replay.extend, {"n": 0}

    def dies(self, *args):
        calls["n"] += 1
        if calls["n"] == 600:  # mid-run, after the checkpoints up to 500 frames
            raise KeyboardInterrupt
        return real(self, *args)

    monkeypatch.setattr(Replay, "extend", dies)
    with pytest.raises(KeyboardInterrupt):
        train.run(_ddpg_cfg(tiny_cfg, tmp_path / "cut"))
    monkeypatch.setattr(Replay, "extend", real)
    resumed = train.run(_ddpg_cfg(tiny_cfg, tmp_path / "cut", resume="true"))
    assert resumed["frames"] == 1000
    assert resumed["returns"] == full["returns"]  # bit for bit


@pytest.mark.integration
def test_ddpg_config_errors(tiny_cfg, tmp_path) -> None:
    with pytest.raises(ValueError, match=r"config algo\.ddpg\.batch_size: expected an int >= 1"):
        train.run(_ddpg_cfg(tiny_cfg, tmp_path / "r", **{"algo.ddpg.batch_size": 0}))
    with pytest.raises(ValueError, match=r"config algo\.ddpg\.polyak_tau: expected a number in"):
        train.run(_ddpg_cfg(tiny_cfg, tmp_path / "r", **{"algo.ddpg.polyak_tau": 2.0}))
    assert not (tmp_path / "r").exists()


@pytest.mark.integration
def test_resume_refuses_other_settings(tiny_cfg, tmp_path) -> None:
    run_dir = tmp_path / "r"
    train.run(tiny_cfg(run_dir=run_dir))
    with pytest.raises(ValueError, match=r"resume=true: the run in .* is finished"):
        train.run(tiny_cfg("resume=true", run_dir=run_dir))
    with pytest.raises(ValueError, match=r"other settings \(config.yaml\): seed: 0 -> 1"):
        train.run(tiny_cfg("resume=true", "seed=1", run_dir=run_dir))


@pytest.mark.integration
def test_smile_train_on_your_own_robot(tiny_cfg, tmp_path) -> None:
    """``env=custom env.xml_file=PATH``: any MJCF with a free or planar root trains."""
    from tests.envs.test_custom import TRIPOD

    xml = tmp_path / "tripod.xml"
    xml.write_text(TRIPOD)
    summary = train.run(tiny_cfg("env=custom", f"env.xml_file={xml}", "doi=podt",
                                 run_dir=tmp_path / "run"))  # fmt: skip
    assert summary["env"] == "smile/CustomJoints-v0" and summary["frames"] == 1536
    saved = (tmp_path / "run" / "config.yaml").read_text()
    assert f"xml_file: {xml}" in saved
    rows = _rows(tmp_path / "run")
    assert len(rows) == 3 and all(math.isfinite(float(r["losses/policy_loss"])) for r in rows)


@pytest.mark.integration
def test_smile_train_with_an_observation_depth(tiny_cfg, tmp_path) -> None:
    """``+env.kwargs.obs_k=1``: the coordination modules take the wider s_i from the layout."""
    summary = train.run(tiny_cfg("+env.kwargs.obs_k=1", "doi=apodt", run_dir=tmp_path / "run"))
    assert summary["frames"] == 1536
    rows = _rows(tmp_path / "run")
    assert all(math.isfinite(float(r["doi/alignment_loss"])) for r in rows)


@pytest.mark.integration
@pytest.mark.parametrize(
    ("env", "partition", "doi", "width"),
    [("halfcheetah", "2x3", "apodt", 3),
     ("hopper", "[[thigh_joint,foot_joint],[leg_joint]]", "podt", 2)],
)  # fmt: skip
def test_a_partitioned_robot_trains_with_its_groups_as_agents(
    env, partition, doi, width, tiny_cfg, tmp_path
) -> None:
    out = train.run(tiny_cfg(f"env={env}", f"env.partition={partition}", f"doi={doi}",
                             "total_frames=1024"))  # fmt: skip
    assert out["frames"] == 1024 and math.isfinite(out["mean"])
    run_dir = tmp_path / "run"
    ck = load_checkpoint(run_dir / "checkpoint.pt")
    [log_std] = [v for k, v in ck["policy"].items() if k.endswith("log_std")]
    assert tuple(log_std.shape) == (2, width)  # two agents, each acting on its group's actuators
    if env == "hopper":  # leg_joint's agent has one actuator: its second entry is padding,
        # mean 0 and std 1 whatever the policy, so its parameter never moves
        init = float(tiny_cfg(f"env={env}").algo.model.init_log_std)
        assert float(log_std[1, 1]) == init and float(log_std[0, 1]) != init
    saved = (run_dir / "config.yaml").read_text()
    assert "partition:" in saved
    rows = list(csv.DictReader(open(run_dir / "metrics.csv")))
    assert rows and all(r["doi/row_entropy"] for r in rows)  # a 2-agent graph, learned
    # the trained policy acts in the PettingZoo env of the same partition
    import smile_marl
    from smile_marl.algos.trained import load_trained

    run = load_trained(run_dir)
    pz = smile_marl.make(run.env_id, **run.settings.env_kwargs)
    obs, _ = pz.reset(seed=0)
    actions, doi = run.act(obs, pz.state())
    assert {a: v.shape for a, v in actions.items()} == {"agent_0": (width,), "agent_1": (width,)}
    assert doi.shape == (2, 2)
    pz.step(actions)
    from smile_marl.explain.cli import explain

    summary = explain(run_dir, out=tmp_path / "explain", max_steps=20, gif_steps=4,
                      renderer="schematic", log=lambda *a: None)  # fmt: skip
    # one graph node per agent, named by its group's joints
    groups = [tuple(g) for g in pz.metadata["joint_names"].values()]
    want = [{"agent": a, "joint": "+".join(g)} for a, g in zip(pz.possible_agents, groups)]
    assert summary["agents"] == want
