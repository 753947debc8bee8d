"""``smile-explain`` end to end on tiny trained runs: files, pictures, labels, errors, fallback."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import smile_marl
from smile_marl.algos.trained import load_trained
from smile_marl.explain import explain, report, views
from smile_marl.explain.postures import segment
from smile_marl.explain.trace import record

FAST = {"gif_steps": 12, "stride": 3, "width": 160, "height": 120, "log": lambda *_: None}
FILES = {
    "summary.json",
    "postures.png",
    "episode.gif",
    "doi_heatmaps.png",
    "doi_over_time.png",
}
ENVS = ["halfcheetah", "hopper", "walker2d", "swimmer", "ant", "humanoid", "many_swimmer"]


def _not_blank(path: Path) -> None:
    img = np.asarray(Image.open(path).convert("RGB"), dtype=np.float64)
    assert img.std() > 5.0, f"{path.name} looks blank"


@pytest.mark.integration
@pytest.mark.render
def test_files_pictures_and_summary(trained, tmp_path: Path) -> None:
    run_dir = trained("halfcheetah", "apodt")
    out = tmp_path / "explain"
    summary = explain(run_dir, out=out, episodes=2, seed=3, renderer="gl", **FAST)
    names = {p.name for p in out.iterdir()}
    assert FILES <= names and "frames" in names
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".smile-explain")]
    for name in ("postures.png", "doi_heatmaps.png", "doi_over_time.png"):
        _not_blank(out / name)
    frames = sorted((out / "frames").iterdir())
    assert {p.stem for p in frames} == set(summary["postures"])
    for p in frames:
        _not_blank(p)
    gif = Image.open(out / "episode.gif")
    assert gif.n_frames == 4  # 12 steps, every 3rd
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["renderer"] == "gl" and on_disk["method"] == "apodt"
    assert [e["seed"] for e in on_disk["episodes"]] == [3, 4]
    steps = sum(p["steps"] for p in on_disk["postures"].values())
    assert steps == sum(e["length"] for e in on_disk["episodes"]) == on_disk["overall"]["steps"]
    n = len(on_disk["agents"])
    for p in on_disk["postures"].values():
        mean = np.array(p["mean_doi"])
        assert mean.shape == (n, n)
        np.testing.assert_allclose(mean.sum(-1), 1.0, atol=1e-5)  # attention rows
        assert p["links"]["bidirectional"] == len(p["links"]["bidirectional_pairs"])


def test_mp4_where_an_encoder_is_installed(tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")  # in the test extra
    import imageio.v3 as iio

    frames = [np.full((121, 161, 3), 40 * k, dtype=np.uint8) for k in range(6)]
    assert report._write_video(frames, 10.0, tmp_path) == []
    video = iio.imread(tmp_path / "episode.mp4")
    assert video.shape[0] == 6 and video.shape[1] >= 121 and video.shape[2] >= 161
    assert Image.open(tmp_path / "episode.gif").n_frames == 6


@pytest.mark.integration
def test_overlay_marks_the_projected_joints(trained) -> None:
    """The drawn joint markers land where the schematic draws the joints."""
    run = load_trained(trained("halfcheetah", "apodt"))
    tr = record(run, episodes=1, seed=0, max_steps=5)
    env = smile_marl.make(run.env_id)
    view = views.SchematicView(env.model, width=320, height=240)
    render = report._Renderer(view, env.model, tr, report.GraphStyle(joint="#00ff00"))
    img = render(2, None, legend=False)
    _, project = view.frame(_data_at(env.model, tr, 2))
    for x, y in project(tr.joint_pos[2]):
        px = img[round(y), round(x)]
        assert px[1] > 200 and px[0] < 80, "a joint marker is not at its projected position"


def _data_at(model, tr, t):
    import mujoco

    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, tr.physics[t], mujoco.mjtState.mjSTATE_PHYSICS)
    mujoco.mj_forward(model, data)
    return data


@pytest.mark.integration
@pytest.mark.render
def test_gl_projection_hits_the_robot(trained) -> None:
    """Projected joint anchors fall on robot pixels: differ from an image without the robot."""
    import mujoco

    run = load_trained(trained("halfcheetah", "apodt"))
    tr = record(run, episodes=1, seed=0, max_steps=3)
    env = smile_marl.make(run.env_id)
    view = views.GLView(env.model, width=320, height=240)
    data = _data_at(env.model, tr, 1)
    with_robot, project = view.frame(data)
    pts = project(tr.joint_pos[1])
    assert ((pts >= 0) & (pts < [320, 240])).all()
    hidden = env.model.geom_bodyid != 0
    env.model.geom_rgba[hidden, 3] = 0.0  # make the robot invisible, same camera
    mujoco.mj_forward(env.model, data)
    without, _ = view.frame(data)
    diff = np.abs(with_robot.astype(int) - without.astype(int)).sum(-1)
    hits = [diff[int(y), int(x)] > 30 for x, y in pts]
    assert sum(hits) >= len(hits) - 1  # a joint may be hidden behind a link


@pytest.mark.integration
def test_posture_labels_agree_with_contacts(trained) -> None:
    run = load_trained(trained("halfcheetah", "apodt"))
    tr = record(run, episodes=2, seed=0)
    labels = segment(tr, "HalfCheetah")
    root, feet = tr.ground[:, 1], tr.ground[:, 2:].any(1)
    assert not tr.ground[labels == "flight"].any()
    assert feet[(labels == "stance") | (labels == "landing")].all()
    assert root[labels == "fallen"].all()
    assert not root[labels != "fallen"].any()
    assert len(labels) == len(tr) == tr.doi.shape[0]


@pytest.mark.integration
@pytest.mark.parametrize("env_name", ENVS)
def test_every_robot(trained, tmp_path: Path, env_name: str) -> None:
    out = tmp_path / "out"
    summary = explain(trained(env_name, "podt"), out=out, renderer="auto", max_steps=20, **FAST)
    assert summary["renderer"] in ("gl", "schematic")  # gl where a context can be made
    _not_blank(out / "postures.png")
    for frame in (out / "frames").iterdir():
        _not_blank(frame)
    if env_name in ("swimmer", "many_swimmer"):
        assert set(summary["postures"]) == {"swimming"}
    assert summary["notes"] and "doi=podt: the DoI is a running estimate" in " ".join(
        summary["notes"]
    )


@pytest.mark.integration
@pytest.mark.parametrize("doi", ["none", "full", "physical", "attention", "podt"])
def test_every_doi_method(trained, tmp_path: Path, doi: str) -> None:
    summary = explain(
        trained("halfcheetah", doi),
        out=tmp_path / "o",
        renderer="schematic",
        max_steps=15,
        **FAST,
    )
    links = summary["overall"]["links"]
    if doi == "none":
        assert links["bidirectional"] == links["one_way"] == 0
        assert summary["overall"]["most_attended"] is None
        assert any("graph is empty" in n for n in summary["notes"])
    elif doi in ("full", "physical"):
        assert links["bidirectional"] > 0 and links["one_way"] == 0  # symmetric graphs


@pytest.mark.integration
def test_single_agent_run_has_no_graph(trained, tmp_path: Path) -> None:
    summary = explain(
        trained("halfcheetah", "none", "env.view=robot"),
        out=tmp_path / "o",
        renderer="schematic",
        max_steps=10,
        **FAST,
    )
    assert summary["method"] == "ppo"
    assert summary["overall"]["links"]["bidirectional"] == 0
    assert len(summary["agents"]) == 6


@pytest.mark.integration
def test_fallback_when_gl_fails(trained, tmp_path: Path, monkeypatch) -> None:
    def broken(*args, **kwargs):
        raise RuntimeError("no EGL display")

    monkeypatch.setattr(views, "GLView", broken)
    said: list[str] = []
    fast = {**FAST, "log": said.append}
    summary = explain(trained(), out=tmp_path / "o", renderer="auto", max_steps=10, **fast)
    assert summary["renderer"] == "schematic"
    assert any("schematic frames" in s and "MUJOCO_GL" in s for s in said)
    _not_blank(tmp_path / "o" / "postures.png")
    with pytest.raises(RuntimeError, match="no OpenGL context"):
        explain(trained(), out=tmp_path / "o2", renderer="gl", max_steps=5, **FAST)
    assert not (tmp_path / "o2").exists()


@pytest.mark.integration
def test_no_checkpoint(tmp_path: Path, trained) -> None:
    run_dir = tmp_path / "copy"
    shutil.copytree(trained(), run_dir)
    (run_dir / "checkpoint.pt").unlink()
    with pytest.raises(ValueError, match="no checkpoint at"):
        explain(run_dir, out=tmp_path / "o", **FAST)
    with pytest.raises(ValueError, match=r"no config\.yaml"):
        explain(tmp_path, out=tmp_path / "o", **FAST)
    assert not (tmp_path / "o").exists()


@pytest.mark.integration
def test_checkpoint_of_another_robot(trained, tmp_path: Path) -> None:
    run_dir = tmp_path / "mixed"
    shutil.copytree(trained("halfcheetah", "apodt"), run_dir)
    shutil.copy(trained("hopper", "podt") / "checkpoint.pt", run_dir / "checkpoint.pt")
    with pytest.raises(ValueError, match="trained with env_id 'smile/HopperJoints-v0'"):
        explain(run_dir, out=tmp_path / "o", **FAST)
    with pytest.raises(ValueError, match="trained with env_id"):
        explain(
            trained(),
            checkpoint=trained("hopper", "podt") / "checkpoint.pt",
            out=tmp_path / "o",
            **FAST,
        )
    assert not (tmp_path / "o").exists()


@pytest.mark.integration
def test_unwritable_output(trained, tmp_path: Path, monkeypatch) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(ValueError, match=r"--out .*: cannot write there"):
        explain(trained(), out=blocker / "sub", **FAST)
    with pytest.raises(ValueError, match="exists and is not a folder"):
        explain(trained(), out=blocker, **FAST)

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr("tempfile.mkdtemp", denied)
    with pytest.raises(ValueError, match="Permission denied"):
        explain(trained(), out=tmp_path / "new" / "deeper", **FAST)
    assert not (tmp_path / "new").exists()


@pytest.mark.integration
def test_failure_leaves_nothing_and_keeps_earlier_output(trained, tmp_path, monkeypatch) -> None:
    out = tmp_path / "o"
    explain(trained(), out=out, renderer="schematic", max_steps=10, **FAST)
    before = (out / "summary.json").read_text()

    def crash(*args, **kwargs):
        (args[0] / "postures.png").write_bytes(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(report, "write_report", crash)
    monkeypatch.setattr("smile_marl.explain.report.write_report", crash)
    with pytest.raises(OSError, match="disk full"):
        explain(trained(), out=out, renderer="schematic", max_steps=10, **FAST)
    assert (out / "summary.json").read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]
    assert not [p for p in out.iterdir() if p.name.startswith(".smile-explain")]


@pytest.mark.integration
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"episodes": 0}, "episodes: expected an int >= 1"),
        ({"renderer": "vulkan"}, "renderer: expected"),
        ({"threshold": 2.0}, "threshold: expected a number in"),
        ({"colours": {"focus": "red"}}, "focus colour"),
        ({"max_steps": 0}, "max_steps"),
        ({"seed": -1}, "seed: expected a non-negative int"),
    ],
)
def test_bad_arguments(trained, tmp_path: Path, kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        explain(trained(), out=tmp_path / "o", **{**FAST, **kwargs})
    assert not (tmp_path / "o").exists()


@pytest.mark.integration
def test_console_script_from_another_folder(trained, tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("smile-explain")
    if not exe.exists():
        pytest.skip("smile-explain is not installed in this environment")
    res = subprocess.run([exe, "--help"], capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 0 and "--threshold" in res.stdout
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}  # chosen by the command
    res = subprocess.run(
        [
            exe,
            str(trained()),
            "--out",
            str(tmp_path / "o"),
            "--max-steps",
            "8",
            "--gif-steps",
            "4",
            "--width",
            "160",
            "--height",
            "120",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert "files in" in res.stdout
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["episodes"][0]["length"] == 8
    res = subprocess.run(
        [exe, str(tmp_path), "--out", str(tmp_path / "x")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert res.returncode == 2 and "smile-explain: run dir" in res.stderr


@pytest.mark.integration
def test_a_cem_run_is_refused_plainly(tiny_cfg_cem, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="trained with algo=cem, which keeps its own networks"):
        explain(tiny_cfg_cem, out=tmp_path / "o", **FAST)
    assert not (tmp_path / "o").exists()


@pytest.mark.integration
@pytest.mark.parametrize("rule", ["matd3", "masac"])
def test_a_per_joint_off_policy_run(tmp_path: Path, rule: str) -> None:
    """``smile-explain`` reads MATD3's and MASAC's actors: the graph it draws is the one they
    act with, and their deterministic actions through the fast path equal the TorchRL policy's."""
    from hydra import compose, initialize_config_dir

    from smile_marl.algos.train import CONFIG_DIR, run
    from tests.explain.conftest import TINY

    small = [f"algo.{rule}.{k}={v}" for k, v in (
        ("learning_starts", 64), ("log_every", 128), ("batch_size", 32), ("hidden", "[16]"),
    )]  # fmt: skip
    run_dir = tmp_path / "run"
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose("config", overrides=[*TINY[4:], "env=hopper", "doi=apodt", f"algo={rule}",
                                           *small, f"run_dir={run_dir}"])  # fmt: skip
    run(cfg)
    summary = explain(run_dir, out=tmp_path / "o", renderer="schematic", max_steps=15, **FAST)
    assert summary["method"] == "apodt" and len(summary["agents"]) == 3
    for p in summary["postures"].values():
        np.testing.assert_allclose(np.array(p["mean_doi"]).sum(-1), 1.0, atol=1e-5)
    trained_run = load_trained(run_dir)
    env = smile_marl.make(trained_run.env_id)
    obs, _ = env.reset(seed=0)
    fast, doi = trained_run.act(obs, env.state())
    slow, doi_ref = trained_run.act_reference(obs, env.state())
    np.testing.assert_allclose(doi, doi_ref, atol=1e-6)
    for agent in trained_run.agents:
        np.testing.assert_allclose(fast[agent], slow[agent], atol=1e-6)
        assert np.all(np.abs(fast[agent]) <= 1.0)


@pytest.mark.integration
def test_a_happo_run(trained, tmp_path: Path) -> None:
    summary = explain(
        trained("hopper", "apodt", "algo=happo"),
        out=tmp_path / "o",
        renderer="schematic",
        max_steps=15,
        **FAST,
    )
    assert summary["method"] == "apodt" and len(summary["agents"]) == 3
    for p in summary["postures"].values():
        np.testing.assert_allclose(np.array(p["mean_doi"]).sum(-1), 1.0, atol=1e-5)
