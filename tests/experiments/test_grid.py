"""The grid runner: plan, skip, resume after a kill, parallel runs (real tiny smile-train runs)."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

pytest.importorskip("torchrl")

from smile_marl import runs as rd
from smile_marl.experiments import grid as G
from tests.tiny import GRID_TINY

TINY = GRID_TINY


def _files(tmp_path: Path, frames: int = 512, methods=("ippo", "ppo")) -> tuple[Path, Path]:
    mfile = tmp_path / "methods.yml"
    mfile.write_text(
        "ippo:\n  overrides: [doi=none, " + ", ".join(TINY) + "]\n"
        "ppo:\n  overrides: [env.view=robot, doi=none, " + ", ".join(TINY) + "]\n"
        "  per_env:\n    hopper: [algo.lr=0.001]\n"
    )
    gfile = tmp_path / "grid.yaml"
    gfile.write_text(
        f"root: {tmp_path / 'runs'}\nframes: {frames}\nenvs: [hopper]\n"
        f"methods: [{', '.join(methods)}]\nseeds: [0]\nextra_seeds: {{hopper: {{ippo: [1]}}}}\n"
    )
    return gfile, mfile


@contextlib.contextmanager
def _grid_cli(gfile: Path, mfile: Path, *extra: str) -> Iterator[subprocess.Popen]:
    """``smile-grid run`` in its own session; whatever is left of it is killed on the way out."""
    cmd = [sys.executable, "-m", "smile_marl.experiments", "run", "--grid", str(gfile)]
    cmd += ["--methods-file", str(mfile), "--threads", "1", *extra]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True
    )
    try:
        yield proc
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        _wait_for_session_to_end(proc.pid)


def _wait_for_session_to_end(sid: int, timeout: float = 30) -> None:
    """Wait until session ``sid`` has no process (a killed trainer holds its lock until gone)."""
    deadline = time.time() + timeout
    while subprocess.run(["pgrep", "-s", str(sid)], capture_output=True).stdout:
        assert time.time() < deadline, f"processes of session {sid} outlived {timeout} s"
        time.sleep(0.1)


def _until(condition: Callable[[], bool], what: str, timeout: float) -> None:
    deadline = time.time() + timeout
    while not condition():
        assert time.time() < deadline, f"{what} in {timeout} s"
        time.sleep(0.1)


def _wait_for(pattern: str, root: Path, timeout: float = 240) -> None:
    _until(lambda: bool(list(root.glob(pattern))), f"nothing matched {pattern}", timeout)


def _wait_for_every_started_run_to_checkpoint(root: Path, runs: int, timeout: float = 240) -> None:
    """Wait until ``runs`` run dirs have started and each holds a ``checkpoint.pt``: killed then,
    every one is ``partial``. (A run killed before its first checkpoint is ``no checkpoint``,
    which a grid leaves alone by design.)"""

    def checkpointed() -> bool:
        started = [d for d in root.glob("*") if d.is_dir() and rd.run_files(d)]
        return len(started) >= runs and all((d / "checkpoint.pt").is_file() for d in started)

    _until(checkpointed, f"{runs} checkpointed runs not seen", timeout)


def test_plan_order_overrides_and_errors(tmp_path: Path) -> None:
    gfile, mfile = _files(tmp_path)
    runs = G.plan(G.load_grid(gfile), G.load_methods(mfile))
    assert [r.name for r in runs] == ["hopper__ippo__0", "hopper__ppo__0", "hopper__ippo__1"]
    assert runs[1].overrides[-1] == "algo.lr=0.001"  # per-robot override last
    assert all(r.state() == "new" for r in runs)
    cmd = runs[0].command(resume=False)
    assert "seed=0" in cmd and "total_frames=512" in cmd and "resume=false" in cmd
    with pytest.raises(ValueError, match="unknown method 'sac'"):
        G.plan(G.load_grid(gfile, methods=["sac"]), G.load_methods(mfile))
    with pytest.raises(ValueError, match="unknown env 'cartpole'"):
        G.plan(G.load_grid(gfile, envs=["cartpole"]), G.load_methods(mfile))
    with pytest.raises(ValueError, match="grid frames: expected an int >= 1"):
        G.load_grid(gfile, frames=0)
    with pytest.raises(ValueError, match="no such file"):
        G.load_methods(tmp_path / "nope.yaml")


def test_a_method_on_some_robots_only(tmp_path: Path) -> None:
    gfile, mfile = _files(tmp_path)
    grid = G.load_grid(gfile, envs=["hopper", "swimmer"])
    grid.method_envs = {"ppo": ["swimmer"]}
    names = [r.name for r in G.plan(grid, G.load_methods(mfile))]
    assert names == ["hopper__ippo__0", "swimmer__ippo__0", "swimmer__ppo__0", "hopper__ippo__1"]
    gfile.write_text(gfile.read_text() + "method_envs: {ppo: [cartpole]}\n")
    with pytest.raises(
        ValueError, match=r"method_envs: method 'ppo': unknown env\(s\) \['cartpole'\]"
    ):
        G.plan(G.load_grid(gfile), G.load_methods(mfile))
    gfile.write_text(gfile.read_text().replace("[cartpole]", "swimmer"))
    with pytest.raises(ValueError, match=r"method_envs: expected \{method: \[env, …\]\}"):
        G.load_grid(gfile)


@pytest.mark.integration
def test_states_skip_done_and_resume_partial(tmp_path: Path) -> None:
    gfile, mfile = _files(tmp_path)
    runs = G.plan(G.load_grid(gfile), G.load_methods(mfile))
    done, partial, _ = runs
    done.run_dir.mkdir(parents=True)
    (done.run_dir / "eval.json").write_text(json.dumps({"frames": 512, "mean": 1.0}))
    partial.run_dir.mkdir(parents=True)
    (partial.run_dir / "checkpoint.pt").write_bytes(b"x")
    assert partial.state() == "partial"  # a checkpoint alone: it carries its config
    (partial.run_dir / "config.yaml").write_text("total_frames: [\n")
    assert partial.state() == "unreadable"
    (partial.run_dir / "config.yaml").write_text("total_frames: 512\n")
    assert [r.state() for r in runs] == ["done", "partial", "new"]
    assert partial.frames_logged() is None  # no metrics.csv yet
    rows = "".join(f"{i},{i * 128},0.1,\n" for i in range(1, 300))  # longer than the tail read
    (partial.run_dir / "metrics.csv").write_text("iteration,frames,time,loss\n" + rows)
    assert partial.frames_logged() == 299 * 128
    (partial.run_dir / "metrics.csv").write_text("iteration,frames,time,loss\n")
    assert partial.frames_logged() is None  # a header only
    (done.run_dir / "eval.json").write_text(json.dumps({"frames": 256, "mean": 1.0}))
    assert done.state() == "other budget"  # a shorter budget is not this grid's run: left alone
    (partial.run_dir / "config.yaml").write_text("total_frames: 256\n")
    assert partial.state() == "other budget"  # never resumed to another budget
    said: list[str] = []
    assert G.run_grid([partial], log=said.append) == {partial.name: "other budget"}
    assert any("total_frames=256" in s for s in said)
    (partial.run_dir / "config.yaml").write_text("total_frames: 512\n")
    assert "resume=true" in partial.command(resume=True)


@pytest.mark.integration
def test_a_run_with_other_settings_is_left_alone(tmp_path: Path, capsys) -> None:
    """A run dir whose saved settings differ from what its method asks for now (a methods file
    edited since) is neither done nor resumed; a setting smile-train added since is no change."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from smile_marl.algos.train import CONFIG_DIR
    from smile_marl.experiments import cli

    gfile, mfile = _files(tmp_path)
    runs = G.plan(G.load_grid(gfile), G.load_methods(mfile))
    ppo = runs[1]  # hopper: algo.lr=0.001 from per_env
    cmd = ppo.command(resume=False)
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose("config", overrides=cmd[cmd.index("smile_marl.algos.train") + 1 :])
    saved = OmegaConf.to_container(cfg, resolve=True)
    del saved["algo"]["clip_epsilon"]  # a key the run's smile-train did not have yet
    ppo.run_dir.mkdir(parents=True)
    (ppo.run_dir / "config.yaml").write_text(OmegaConf.to_yaml(saved))
    (ppo.run_dir / "eval.json").write_text(json.dumps({"frames": 512, "mean": 1.0}))
    assert ppo.config_changes() == {} and ppo.state() == "done"

    saved["algo"]["lr"], saved["seed"] = 3e-4, 0  # run before per_env asked for 1e-3
    (ppo.run_dir / "config.yaml").write_text(OmegaConf.to_yaml(saved))
    assert ppo.config_changes() == {"algo.lr": (3e-4, 0.001)}
    assert ppo.state() == "other config" and not ppo.finished
    said: list[str] = []
    assert G.run_grid([ppo], log=said.append) == {ppo.name: "other config"}
    assert any("algo.lr: 0.0003 there, 0.001 asked" in s for s in said)
    (ppo.run_dir / "eval.json").unlink()
    (ppo.run_dir / "checkpoint.pt").write_bytes(b"x")
    assert ppo.state() == "other config"  # never resumed under other settings either

    (ppo.run_dir / "checkpoint.pt").unlink()
    (ppo.run_dir / "eval.json").write_text(json.dumps({"frames": 512, "mean": 1.0}))
    (ppo.run_dir / "metrics.csv").write_text("iteration,frames\n1,512\n")
    cli.main(
        [
            "report",
            "--root",
            str(ppo.run_dir.parent),
            "--out",
            str(tmp_path / "out"),
            "--methods-file",
            str(mfile),
        ]
    )
    err = capsys.readouterr().err
    assert "hopper__ppo__0 is reported as 'ppo' but was run with other settings" in err
    assert "algo.lr: 0.0003 there, 0.001 asked" in err

    # without --root/--out the grid file's root and results folder are used
    gfile.write_text(gfile.read_text() + f"results: {tmp_path / 'published'}\n")
    cli.main(["report", "--grid", str(gfile), "--methods-file", str(mfile)])
    rows = (tmp_path / "published" / "final_returns.csv").read_text().splitlines()
    assert rows[1].startswith("hopper,ppo,0,512,")


@pytest.mark.integration
def test_published_runs_count_as_done(tmp_path: Path) -> None:
    """A run published in the grid's results folder (and absent from its root) is not rerun,
    unless it was published with a smaller budget; a run dir of the same name takes precedence."""
    gfile, mfile = _files(tmp_path)
    results = tmp_path / "results"
    results.mkdir()
    (results / "final_returns.csv").write_text(
        "env,method,seed,frames,return\nhopper,ippo,0,512,3.0\nhopper,ppo,0,256,1.0\n"
    )
    assert [r.state() for r in G.plan(G.load_grid(gfile), G.load_methods(mfile))] == ["new"] * 3
    runs = G.plan(G.load_grid(gfile, results=str(results)), G.load_methods(mfile))
    assert [r.state() for r in runs] == ["published", "new", "new"]
    assert runs[0].finished and not runs[1].finished
    assert G.run_grid([runs[0]], log=lambda s: None) == {runs[0].name: "done"}
    runs[0].run_dir.mkdir(parents=True)
    (runs[0].run_dir / "checkpoint.pt").write_bytes(b"x")
    (runs[0].run_dir / "config.yaml").write_text("total_frames: 512\n")
    assert runs[0].state() == "partial"  # a run dir in progress is resumed, not skipped


@pytest.mark.integration
def test_run_kill_and_resume_in_parallel(tmp_path: Path) -> None:
    """A grid killed mid-run resumes its partial runs, skips finished ones, and completes."""
    gfile, mfile = _files(tmp_path, frames=1024)
    with _grid_cli(gfile, mfile, "--jobs", "2"):
        # both running runs checkpointed: then kill everything (on the way out)
        _wait_for_every_started_run_to_checkpoint(tmp_path / "runs", runs=2)
    runs = G.plan(G.load_grid(gfile), G.load_methods(mfile))
    states = [r.state() for r in runs]
    assert "partial" in states and "done" not in states, states

    said: list[str] = []
    outcome = G.run_grid(runs, jobs=2, threads=1, log=said.append)
    assert set(outcome.values()) == {"done"}, (outcome, said)
    assert any("(resume)" in s for s in said)
    for r in runs:
        ev = json.loads((r.run_dir / "eval.json").read_text())
        assert ev["frames"] == 1024 and ev["seed"] == r.seed
    said.clear()
    G.run_grid(runs, jobs=2, log=said.append)  # everything done: nothing started
    assert not any("start" in s for s in said)
    assert "3 done, 0 to run" in said[0]


@pytest.mark.integration
def test_stop_lets_the_running_run_finish_and_starts_no_more(tmp_path: Path) -> None:
    gfile, mfile = _files(tmp_path)
    root = tmp_path / "runs"
    assert G.request_stop(root) == []  # nothing runs there: nothing asked
    with _grid_cli(gfile, mfile) as proc:
        _wait_for(f"*/{rd.LOCK_FILE}", root)  # the first run has started
        runners = G.live_runners(root)
        assert [(r.pid, r.host, r.launcher) for r in runners] == [
            (proc.pid, socket.gethostname(), "local")
        ]
        assert G.request_stop(root) == runners
        out, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, out
    assert "stop requested; 2 run(s) not started" in out
    assert "1/3 runs done" in out and "2 stopped" in out
    states = [r.state() for r in G.plan(G.load_grid(gfile), G.load_methods(mfile))]
    assert states == ["done", "new", "new"]
    assert not list(root.glob(".runner.*")) and not list(root.glob(".stop.*"))
    assert all(rd.holder(d) is None for d in root.iterdir() if d.is_dir())  # no lock held


@pytest.mark.integration
def test_stop_now_and_sigterm_stop_the_running_runs_for_a_resume(tmp_path: Path) -> None:
    gfile, mfile = _files(tmp_path, frames=4096)
    root = tmp_path / "runs"
    with _grid_cli(gfile, mfile, "--jobs", "2") as proc:
        _wait_for("*/checkpoint.pt", root)
        asked = G.request_stop(root, now=True)  # SIGTERM to the grid (it is on this host)
        assert [r.pid for r in asked] == [proc.pid]
        out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, out
    assert "interrupted; stopping the running runs" in out
    states = [r.state() for r in G.plan(G.load_grid(gfile), G.load_methods(mfile))]
    assert "partial" in states and "done" not in states, states
    assert not list(root.glob(".runner.*"))
    assert all(rd.holder(d) is None for d in root.iterdir() if d.is_dir())
    # the trainings went with the grid: nothing is left running
    time.sleep(1)
    assert subprocess.run(["pgrep", "-s", str(proc.pid)], capture_output=True).stdout == b""


@pytest.mark.integration
def test_stale_runner_files_are_ignored(tmp_path: Path) -> None:
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / f".runner.{dead.pid}").write_text("")
    (tmp_path / ".runner.notapid").write_text("")
    assert G.live_runners(tmp_path) == [] and G.request_stop(tmp_path) == []
    assert not list(tmp_path.glob(".stop.*"))


@pytest.mark.integration
def test_failed_run_is_reported(tmp_path: Path) -> None:
    mfile = tmp_path / "m.yaml"
    mfile.write_text("broken:\n  overrides: [algo.minibatch_size=100000]\n")
    gfile = tmp_path / "g.yaml"
    gfile.write_text(
        f"root: {tmp_path / 'r'}\nframes: 256\nenvs: [hopper]\nmethods: [broken]\nseeds: [0]\n"
    )
    runs = G.plan(G.load_grid(gfile), G.load_methods(mfile))
    outcome = G.run_grid(runs, log=lambda *_: None)
    assert outcome["hopper__broken__0"].startswith("failed")
    assert "config algo.minibatch_size" in (tmp_path / "r" / "hopper__broken__0.log").read_text()


_HOLD = "import sys, time; from smile_marl import runs as rd; rd.lock(sys.argv[1]); \
print('held', flush=True); time.sleep(60)"


@pytest.mark.integration
def test_a_run_held_by_a_live_process_is_skipped(tmp_path: Path) -> None:
    gfile, mfile = _files(tmp_path)
    runs = G.plan(G.load_grid(gfile), G.load_methods(mfile))
    runs[0].run_dir.mkdir(parents=True)
    holder = subprocess.Popen(
        [sys.executable, "-c", _HOLD, str(runs[0].run_dir)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        assert runs[0].running_elsewhere() and f"pid {holder.pid}" in runs[0].holder()
        said: list[str] = []
        outcome = G.run_grid(runs[:1], log=said.append)
        assert outcome == {runs[0].name: "running elsewhere"}
        assert f"pid {holder.pid}" in said[-1]
        assert rd.run_files(runs[0].run_dir) == []  # nothing written
    finally:
        holder.kill()
        holder.wait()
    assert not runs[0].running_elsewhere()  # the lock died with its holder: nothing stale


@pytest.mark.integration
def test_a_grid_killed_by_sigkill_leaves_no_trainer_and_its_rerun_resumes(tmp_path: Path) -> None:
    gfile, mfile = _files(tmp_path, frames=1024, methods=("ippo",))
    root = tmp_path / "runs"
    with _grid_cli(gfile, mfile) as proc:
        _wait_for("*/checkpoint.pt", root)
        os.kill(proc.pid, signal.SIGKILL)  # the grid alone: its trainer must follow it
        proc.wait()
        _wait_for_session_to_end(proc.pid)  # its trainer must follow it
    runs = G.plan(G.load_grid(gfile), G.load_methods(mfile))
    assert all(not r.running_elsewhere() for r in runs)
    said: list[str] = []
    outcome = G.run_grid(runs, jobs=2, threads=1, log=said.append)
    assert set(outcome.values()) == {"done"}, outcome
    assert any("(resume)" in s for s in said)
    for r in runs:
        its = [int(x.split(",")[0]) for x in (r.run_dir / "metrics.csv").read_text().split()[1:]]
        assert its == list(range(1, 1024 // 128 + 1)), r.name  # every iteration once


@pytest.mark.integration
def test_two_grids_on_one_root_never_run_one_run_twice(tmp_path: Path) -> None:
    gfile, mfile = _files(tmp_path, frames=768)
    with _grid_cli(gfile, mfile) as a, _grid_cli(gfile, mfile) as b:
        out_a, _ = a.communicate(timeout=600)
        out_b, _ = b.communicate(timeout=600)
    assert a.returncode == 0 and b.returncode == 0, out_a + out_b
    runs = G.plan(G.load_grid(gfile), G.load_methods(mfile))
    for r in runs:
        starts = (out_a + out_b).count(f"start  {r.name} ")
        assert starts == 1, (r.name, out_a, out_b)
        assert r.state() == "done"
    assert "FAIL" not in out_a + out_b


def _status(gfile: Path, mfile: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "smile_marl.experiments", "status", "--grid", str(gfile)]
    return subprocess.run(
        [*cmd, "--methods-file", str(mfile)], capture_output=True, text=True, timeout=120
    )


@pytest.mark.integration
def test_a_run_dir_without_checkpoint_is_left_alone_and_reported(tmp_path: Path) -> None:
    gfile, mfile = _files(tmp_path, methods=("ippo",))
    runs = G.plan(G.load_grid(gfile), G.load_methods(mfile))
    d = runs[0].run_dir
    d.mkdir(parents=True)
    (d / "metrics.csv").write_text("iteration,frames\n1,128\n")
    (d / "config.yaml").write_text("someone's: run\n")
    assert runs[0].state() == "no checkpoint"
    out = _status(gfile, mfile)
    assert "no checkpoint hopper__ippo__0  (left alone" in out.stdout, out.stdout
    said: list[str] = []
    outcome = G.run_grid(runs[:1], log=said.append)
    assert outcome == {runs[0].name: "no checkpoint"}
    assert "left alone" in said[-1] and "metrics.csv" in said[-1]
    assert (d / "metrics.csv").read_text() == "iteration,frames\n1,128\n"  # untouched
    (d / "eval.json").write_text("{broken")
    assert runs[0].state() == "unreadable"


@pytest.mark.integration
@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("root: r\nframes: 1\nenvs: [hopper\n", "not valid YAML at line"),
        ("- just a list\n", "expected a mapping"),
        ("root: r\nframes: 1\nenvs: [hopper]\nmethods: [ippo]\n", "missing 'seeds'"),
        ("root: r\nframes: x\nenvs: [hopper]\nmethods: [ippo]\nseeds: [0]\n", "grid frames"),
        ("root: r\nframes: 1\nenvs: [hopper]\nmethods: [ippo]\nseeds: [a]\n", "seed"),
        ("root: r\nframes: 1\nenvs: [hopper]\nmethods: ['../../x']\nseeds: [0]\n", "'../../x'"),
    ],
)
def test_malformed_grid_files_are_one_line_errors(tmp_path: Path, text: str, needle: str) -> None:
    gfile, mfile = _files(tmp_path)
    gfile.write_text(text)
    out = _status(gfile, mfile)
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith("smile-grid: ") and needle in line, line


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("ippo: [doi=none\n", "not valid YAML"),
        ("../../x:\n  overrides: [doi=none]\n", "'../../x'"),
        ("a/b:\n  overrides: [doi=none]\n", "'a/b'"),
        ("a__b:\n  overrides: [doi=none]\n", "'a__b'"),
        ("ippo:\n  overrides: doi=none\n", "overrides must be a list"),
        ("ippo:\n  overrides: []\n  per_env: {hopper: 3}\n", "per_env.hopper"),
    ],
)
def test_malformed_methods_files(tmp_path: Path, text: str, needle: str) -> None:
    mfile = tmp_path / "m.yml"
    mfile.write_text(text)
    with pytest.raises(ValueError, match="methods file") as err:
        G.load_methods(mfile)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_published_a_podt_variants_pin_their_settings() -> None:
    """Every A-PODT variant in the shipped methods file names its support, τ and critic, so
    that its published runs keep describing their configuration when A-PODT's defaults change
    (only ``apodt`` itself follows the defaults)."""
    repo = Path(__file__).resolve().parents[2] / "smile_marl" / "configs" / "grid"
    for name in ("methods.yml", "tuning_methods.yml"):
        for method, spec in G.load_methods(repo / name).items():
            if not method.startswith("apodt") or (name, method) == ("methods.yml", "apodt"):
                continue
            keys = {o.split("=")[0] for o in spec["overrides"]}
            assert {"doi.kwargs.support", "doi.kwargs.tau", "algo.model.critic"} <= keys, (
                name,
                method,
            )


@pytest.mark.parametrize(
    "grid_file, methods_file",
    [
        ("paper.yml", "methods.yml"),
        ("tuning.yml", "tuning_methods.yml"),
        ("baselines_tuning.yml", "baselines_tuning_methods.yml"),
        ("study.yml", "study_methods.yml"),
        ("offpolicy.yml", "offpolicy_methods.yml"),
    ],
)
def test_shipped_grids_compose(grid_file: str, methods_file: str) -> None:
    """Every run of the shipped grid files composes into a valid smile-train config (a typo in
    an override fails here, not hours into a grid)."""
    from hydra import compose, initialize_config_dir

    from smile_marl.algos.config import derive
    from smile_marl.algos.train import CONFIG_DIR

    repo = CONFIG_DIR / "grid"
    grid = G.load_grid(repo / grid_file)
    runs = G.plan(grid, G.load_methods(repo / methods_file))
    assert {r.method for r in runs} == set(grid.methods)
    seen = set()
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        for r in runs:
            if (r.env, r.method) in seen:
                continue
            seen.add((r.env, r.method))
            cmd = r.command(resume=False)
            overrides = cmd[cmd.index("smile_marl.algos.train") + 1 :]
            cfg = compose("config", overrides=overrides)
            s = derive(cfg)  # every section checked against its schema
            assert s.total_frames == r.frames


def test_the_study_grid_is_the_registered_design() -> None:
    """docs/study/PREREGISTRATION.md: 160 runs; seeds 100-109 on HalfCheetah, 100-104 elsewhere;
    Swimmer and Ant with four methods each; every study method evaluates 20 episodes every 100k."""
    from collections import Counter

    from smile_marl.algos.train import CONFIG_DIR

    grid = G.load_grid(CONFIG_DIR / "grid" / "study.yml")
    methods = G.load_methods(CONFIG_DIR / "grid" / "study_methods.yml")
    runs = G.plan(grid, methods)
    assert len(runs) == 160 and {r.frames for r in runs} == {1_000_000}
    seeds = {env: sorted({r.seed for r in runs if r.env == env}) for env in grid.envs}
    assert seeds["halfcheetah"] == list(range(100, 110))
    assert all(seeds[e] == list(range(100, 105)) for e in ("walker2d", "hopper", "swimmer", "ant"))
    cells = Counter((r.env, r.method) for r in runs)
    assert {m for e, m in cells if e == "swimmer"} == {"ppo", "mappo", "apodt", "apodt_paper"}
    assert {m for e, m in cells if e == "ant"} == {"ppo", "mappo", "full_central", "apodt"}
    for spec in methods.values():
        assert "algo.eval.every=100000" in spec["overrides"]
        assert "algo.eval.episodes=20" in spec["overrides"]


def test_a_grid_reads_its_named_results_table(tmp_path: Path) -> None:
    gfile, mfile = _files(tmp_path)
    results = tmp_path / "study"
    results.mkdir()
    (results / "results.csv").write_text(
        "env,method,seed,frames,return\nhopper,ippo,1,1003520,3.0\n"
    )
    gfile.write_text(gfile.read_text() + f"results: {results}\nresults_table: results.csv\n")
    runs = G.plan(G.load_grid(gfile), G.load_methods(mfile))
    assert [r.state() for r in runs] == ["new", "new", "published"]
    gfile.write_text(gfile.read_text().replace("results.csv", "../x.csv"))
    with pytest.raises(ValueError, match="results_table must be a file name"):
        G.load_grid(gfile)


@pytest.mark.integration
def test_a_crafted_checkpoint_in_the_grid_root_fails_its_run_and_runs_nothing(
    tmp_path: Path,
) -> None:
    """The grid resumes a partial run with resume=true: the trainer's safe load refuses the
    planted payload, the run fails with the reason in its log, and the payload never runs."""
    from tests.runs.test_checkpoint import plant_payload

    gfile, mfile = _files(tmp_path, methods=("ippo",))
    runs = G.plan(G.load_grid(gfile), G.load_methods(mfile))
    assert G.run_grid(runs[:1], threads=1, log=lambda *_: None) == {runs[0].name: "done"}
    d, marker = runs[0].run_dir, tmp_path / "pwned"
    (d / "eval.json").unlink()
    plant_payload(d / "checkpoint.pt", marker)
    assert runs[0].state() == "partial"
    outcome = G.run_grid(runs[:1], threads=1, log=lambda *_: None)
    assert outcome == {runs[0].name: "failed (exit 2)"}
    log = (d.parent / f"{runs[0].name}.log").read_text()
    assert "refused by the safe load" in log and "exec" in log
    assert not marker.exists()


def test_a_run_dir_of_smile_marl_0_1_is_compared_as_upgraded_and_resumed_only_after(
    tmp_path: Path,
) -> None:
    """A 0.1 run dir says ``doi.critic``: a finished one compares at 0.2's key (its result
    stands), a partial one is left alone naming ``smile-upgrade`` (a resume would refuse it)."""
    from omegaconf import OmegaConf

    mfile = tmp_path / "methods.yml"
    mfile.write_text("mappo:\n  overrides: [doi=none, algo.model.critic=centralized]\n")
    gfile = tmp_path / "grid.yml"
    gfile.write_text(f"root: {tmp_path / 'runs'}\nframes: 512\nenvs: [hopper]\n"
                     "methods: [mappo]\nseeds: [0]\n")  # fmt: skip
    (run,) = G.plan(G.load_grid(gfile), G.load_methods(mfile))
    saved = {"env": {"name": "hopper"}, "doi": {"method": "none", "critic": "centralized",
             "kwargs": {}}, "algo": {}, "seed": 0, "total_frames": 512}  # fmt: skip
    run.run_dir.mkdir(parents=True)
    (run.run_dir / "config.yaml").write_text(OmegaConf.to_yaml(saved))
    assert run.config_changes() == {}
    saved["doi"]["critic"] = "decentralized"
    (run.run_dir / "config.yaml").write_text(OmegaConf.to_yaml(saved))
    assert run.config_changes() == {"algo.model.critic": ("decentralized", "centralized")}
    saved["doi"]["critic"] = "centralized"
    (run.run_dir / "config.yaml").write_text(OmegaConf.to_yaml(saved))
    (run.run_dir / "checkpoint.pt").write_bytes(b"")  # a partial run
    assert run.state() == "smile_marl 0.1" and run.state() in G.LEFT_ALONE
    assert f"smile-upgrade {run.run_dir}" in G._why_left_alone(run, run.state())
