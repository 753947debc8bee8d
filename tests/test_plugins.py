"""Plugins: a DoI method with its own auxiliary loss and a new learning rule, from a file outside
the package, trained through ``smile-train`` (examples/plugins/); their config groups from the
user's own folder; nothing that reads a run dir imports the plugins it names."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torchrl")

from smile_marl.plugins import load_plugins
from tests.runs.helpers import smile_train_here, train_cmd
from tests.tiny import tiny_settings

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "plugins"
PLUGIN = EXAMPLE / "smile_plugin_example.py"
# the on-policy group's keys only where the rule has them (random_search has its own)
ON_POLICY = tiny_settings(epochs=1, total_frames=None, checkpoint_every=None)[:4]
TINY = [*tiny_settings(on_policy=False, total_frames=None, checkpoint_every=None),
        "progress=false", "env=hopper"]  # fmt: skip


def _train(*args: str, cwd: Path, plugin: bool = True) -> subprocess.CompletedProcess:
    """``smile-train`` with the plugin (in this process, which then has it registered), or
    without it (in a process of its own, which has never imported it)."""
    extra = [f"plugins=[{PLUGIN}]"] if plugin else []
    extra.append(f"hydra.searchpath=[file://{EXAMPLE / 'configs'}]")
    if "algo=random_search" not in args:
        extra += ON_POLICY
    if plugin:
        return smile_train_here(*extra, *TINY, *args, cwd=cwd)
    return subprocess.run(
        [*train_cmd(), *extra, *TINY, *args], capture_output=True, text=True, cwd=cwd, timeout=600
    )


@pytest.fixture(scope="module")
def static_runs(tmp_path_factory) -> dict[float, Path]:
    """Two runs of the plugin's ``learned_static`` method, without and with its auxiliary loss
    (``sparsity`` 0 and 10), trained through ``smile-train``."""
    tmp = tmp_path_factory.mktemp("static")
    runs = {}
    for sparsity in (0.0, 10.0):
        run_dir = tmp / f"s{sparsity}"
        out = _train("doi=learned_static", f"doi.kwargs.sparsity={sparsity}",
                     "total_frames=1024", f"run_dir={run_dir}", cwd=tmp)  # fmt: skip
        assert out.returncode == 0, out.stderr
        assert "learned_static seed=0: final evaluation return" in out.stdout
        assert json.loads((run_dir / "eval.json").read_text())["frames"] == 1024
        runs[sparsity] = run_dir
    return runs


@pytest.mark.integration
@pytest.mark.slow
def test_a_plugin_doi_method_with_an_auxiliary_loss_trains_through_smile_train(
    static_runs: dict[float, Path],
) -> None:
    runs = static_runs
    import yaml

    saved = yaml.safe_load((runs[0.0] / "config.yaml").read_text())
    assert saved["plugins"] == [str(PLUGIN)] and saved["doi"]["method"] == "learned_static"
    import csv

    # the method's own metric: a column after the shared ones, a value every iteration
    for sparsity, run_dir in runs.items():
        rows = list(csv.DictReader(open(run_dir / "metrics.csv")))
        assert list(rows[0])[-1] == "doi/learned_static/sparsity_loss"
        values = [float(r["doi/learned_static/sparsity_loss"]) for r in rows]
        assert len(values) == 2 and (all(v == 0.0 for v in values) if sparsity == 0.0 else
                                     all(v > 0.0 for v in values))  # fmt: skip

    # the run loads back with its plugin named (without it: test_without_the_plugin_…)
    import torch

    from smile_marl.algos.trained import load_trained

    entropy = {}
    for sparsity, run_dir in runs.items():
        run = load_trained(run_dir, plugins=[str(PLUGIN)])
        w = run.coordination.weights().detach()
        entropy[sparsity] = float(-(w * torch.log(w)).sum(-1).mean())
    assert entropy[10.0] < entropy[0.0]  # the auxiliary loss reached the backward pass


@pytest.mark.integration
def test_a_plugin_doi_methods_auxiliary_loss_trains_the_per_joint_off_policy_actors(
    tmp_path: Path,
) -> None:
    """``algo=matd3`` drives the plugin's hooks from replayed transitions: its auxiliary loss
    reaches the actor's backward pass, its metric is logged, and the run loads back."""
    import csv

    import torch

    from smile_marl.algos.trained import load_trained

    small = [f"algo.matd3.{k}={v}" for k, v in (
        ("learning_starts", 100), ("log_every", 200), ("batch_size", 32), ("hidden", "[16]"),
        ("policy_frequency", 1), ("actor_lr", 0.01),
    )]  # fmt: skip
    entropy = {}
    for sparsity in (0.0, 10.0):
        run_dir = tmp_path / f"s{sparsity}"
        out = smile_train_here(
            f"plugins=[{PLUGIN}]", f"hydra.searchpath=[file://{EXAMPLE / 'configs'}]", *TINY,
            "algo=matd3", "doi=learned_static",
            f"doi.kwargs.sparsity={sparsity}", *small, "total_frames=600",
            f"run_dir={run_dir}", cwd=tmp_path,
        )  # fmt: skip
        assert out.returncode == 0, out.stderr[-3000:]
        rows = list(csv.DictReader(open(run_dir / "metrics.csv")))
        values = [float(r["doi/learned_static/sparsity_loss"]) for r in rows[1:]]
        assert values and (all(v == 0.0 for v in values) if sparsity == 0.0 else
                           all(v > 0.0 for v in values))  # fmt: skip
        w = load_trained(run_dir, plugins=[str(PLUGIN)]).coordination.weights().detach()
        entropy[sparsity] = float(-(w * torch.log(w)).sum(-1).mean())
    assert entropy[10.0] < entropy[0.0]


@pytest.mark.integration
@pytest.mark.slow
def test_a_plugin_learning_rule_trains_resumes_and_checks_its_own_settings(
    tmp_path: Path,
) -> None:
    robot = ["algo=random_search", "env.view=robot", "doi=none"]
    run_dir = tmp_path / "rs"
    out = _train(*robot, "total_frames=2000", f"run_dir={run_dir}", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    rows = (run_dir / "metrics.csv").read_text().splitlines()
    first = len(rows)
    assert first >= 3 and json.loads((run_dir / "eval.json").read_text())["frames"] >= 2000
    assert rows[0].endswith(",random_search/step_norm")  # the rule's own metric, every row
    assert all(float(r.rsplit(",", 1)[1]) > 0 for r in rows[1:])
    out = _train(*robot, "total_frames=4000", "resume=true", f"run_dir={run_dir}", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert len((run_dir / "metrics.csv").read_text().splitlines()) > first  # it went on
    bad = _train(*robot, "algo.random_search.noise=-1", f"run_dir={tmp_path / 'x'}", cwd=tmp_path)
    assert bad.returncode == 2 and not (tmp_path / "x").exists()
    assert bad.stderr.strip().splitlines() == [
        "smile-train: config algo.random_search.noise: expected a number > 0, got -1"
    ]
    joints = _train("algo=random_search", f"run_dir={tmp_path / 'y'}", cwd=tmp_path)
    assert joints.returncode == 2
    assert "env.view: expected robot with algo=random_search" in joints.stderr
    changed = _train(*robot, "total_frames=4000", "resume=true", f"run_dir={run_dir}", "plugins=[]",
                     cwd=tmp_path, plugin=False)  # fmt: skip
    assert (
        changed.returncode == 2 and "algo.loss: no learning rule 'random_search'" in changed.stderr
    )


@pytest.mark.integration
def test_without_the_plugin_its_names_are_unknown_in_one_line(
    tmp_path: Path, static_runs: dict[float, Path]
) -> None:
    """In a process that never imported the plugin: its method is unknown to smile-train, and
    its run loads back only with the plugin named (a run dir never imports code by itself)."""
    out = _train("doi=learned_static", f"run_dir={tmp_path / 'r'}", cwd=tmp_path, plugin=False)
    assert out.returncode == 2 and not (tmp_path / "r").exists()
    assert len(out.stderr.strip().splitlines()) == 1
    assert "doi.method: expected one of" in out.stderr and "'learned_static'" in out.stderr
    code = (
        "import sys\n"
        "from smile_marl.algos.trained import load_trained\n"
        "try:\n"
        f"    load_trained({str(static_runs[0.0])!r})\n"
        "except ValueError as err:\n"
        "    print(err)\n"
        "assert 'smile_plugin_example' not in str(sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, timeout=300)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert re.search(r"the run used plugins \[.*smile_plugin_example", out.stdout), out.stdout


def test_load_plugins_errors_name_the_plugin(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"config plugins: cannot import 'no_such_mod_x'"):
        load_plugins(["no_such_mod_x"])
    with pytest.raises(ValueError, match=r"cannot import '.*missing\.py' \(FileNotFoundError"):
        load_plugins([str(tmp_path / "missing.py")])
    broken = tmp_path / "broken.py"
    broken.write_text("raise RuntimeError('my plugin is broken')\n")
    with pytest.raises(ValueError, match=r"\(RuntimeError: my plugin is broken\)"):
        load_plugins([str(broken)])
    with pytest.raises(ValueError, match="expected a list of module names"):
        load_plugins("my_plugin.py")
    ok = tmp_path / "ok_plugin.py"
    ok.write_text("COUNT = globals().get('COUNT', 0) + 1\n")
    first = load_plugins([str(ok)])[0]
    assert load_plugins([str(ok)])[0] is first and first.COUNT == 1  # imported once
    assert load_plugins(None) == [] and load_plugins([]) == []


@pytest.mark.integration
def test_a_py_plugin_with_ray_collection_is_one_line_not_a_hang(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    out = _train("doi=none", "collector=ray", f"run_dir={tmp_path / 'r'}", cwd=tmp_path)
    assert out.returncode == 2, out.stderr[-2000:]
    [line] = out.stderr.strip().splitlines()
    assert "with collector=ray" in line and "never from a .py path" in line, line
    assert not (tmp_path / "r").exists()
