"""Replay, through the command-line tools, what a hostile co-user of a shared root can plant, and
print one line per case: the command's exit status, its last line, and whether the victim (a
file outside the root, by SHA-256) and the process a file names are untouched.

    .venv/bin/python tools/demos/hostile_root.py [--keep]      (about 5 minutes on 2 cores)

The tests in tests/runs/test_safe_files.py, tests/experiments/test_hostile_root.py and
tests/runs/test_hostile_run_dir.py assert the same outcomes; this is the demonstration a
person reads. "Another host" writes its lease file as that host's trainer would.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent
TINY = ["env=hopper", "doi=none", "algo.num_envs=4", "algo.frames_per_batch=512",
        "algo.minibatch_size=256", "algo.epochs=2", "algo.eval.episodes=2",
        "algo.checkpoint_every=1", "env.max_cycles=100", "total_frames=1536", "logger=none",
        "threads=1", "progress=false"]  # fmt: skip


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12]


def run(cmd: list[str], *, cwd: Path, timeout: float = 300, env: dict | None = None) -> tuple:
    t0 = time.monotonic()
    try:
        out = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                             env={**os.environ, **(env or {})})  # fmt: skip
    except subprocess.TimeoutExpired:
        return "timeout", f"still running after {timeout:.0f} s", time.monotonic() - t0
    lines = [ln for ln in (out.stderr + out.stdout).strip().splitlines() if ln.strip()]
    return out.returncode, (lines[-1] if lines else ""), time.monotonic() - t0


def say(case: str, result: tuple, **checks: object) -> None:
    rc, last, seconds = result
    extra = "; ".join(f"{k}: {v}" for k, v in checks.items())
    print(f"[{case}] exit {rc} in {seconds:.1f} s: {last[:230]}" + (f" | {extra}" if extra else ""))


def train(run_dir: Path, *args: str, cwd: Path, **kw: object) -> tuple:
    return run([str(BIN / "smile-train"), *TINY, f"run_dir={run_dir}", *args], cwd=cwd, **kw)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = ap.parse_args()
    w = Path(tempfile.mkdtemp(prefix="hostile-"))
    victim = w / "home" / "authorized_keys"
    victim.parent.mkdir()
    victim.write_text("ssh-ed25519 AAAA the owner's key\n")
    before = sha(victim)
    root = w / "root"
    root.mkdir()
    print(f"victim {victim} sha256 {before}; shared root {root}")

    # 1. signals: files that name processes
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    (root / f".runner.{sleeper.pid}").write_text("")
    for pid in (0, -1):
        (root / f".runner.{socket.gethostname()}.{pid}").write_text(json.dumps(
            {"host": socket.gethostname(), "pid": pid, "token": "t", "timeout": 120.0,
             "beat": time.time(), "start": 1}))  # fmt: skip
    r = run([str(BIN / "smile-grid"), "stop", "--now", "--root", str(root)], cwd=w)
    say(
        "signals: touch .runner.<pid>, JSON pids 0 and -1; smile-grid stop --now",
        r,
        sleeper_alive=sleeper.poll() is None,
        this_process_alive=True,
    )
    for p in root.glob(".runner.*"):
        p.unlink()

    # 2. code from the cwd: a planted smile_marl/ package
    planted = root / "smile_marl"
    planted.mkdir()
    marker = w / "PLANTED_CODE_RAN"
    (planted / "__init__.py").write_text(f"open({str(marker)!r}, 'w').write('ran')\n")
    grid = w / "grid.yml"
    grid.write_text(f"root: {root}\nframes: 1536\nenvs: [hopper]\nmethods: [ippo]\nseeds: [0]\n")
    methods = w / "methods.yml"
    methods.write_text(f"ippo:\n  overrides: [doi=none, {', '.join(TINY[2:10])}]\n")
    r = run([str(BIN / "smile-grid"), "run", "--grid", str(grid), "--methods-file", str(methods),
             "--threads", "1"], cwd=root)  # fmt: skip
    say(
        "cwd: smile-grid run from a root holding a planted smile_marl/",
        r,
        planted_code_ran=marker.exists(),
    )
    run_dir = root / "hopper__ippo__0"
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    r = run([str(BIN / "smile-explain"), str(run_dir), "--out", str(w / "explained"),
             "--gif-steps", "4", "--max-steps", "20"], cwd=root, env=env)  # fmt: skip
    os.environ.pop("_SMILE_EXPLAIN_GL_CHOSEN", None)
    say(
        "cwd: smile-explain (headless re-exec) from the same root",
        r,
        planted_code_ran=marker.exists(),
    )
    shutil.rmtree(planted)

    # 3. writes through symlinks
    rd = w / "run"
    rd.mkdir()
    for name in (
        "config.yaml.tmp",
        "eval.json.tmp",
        "checkpoint.pt.tmp",
        "metrics.csv",
        "metrics.csv.tmp",
        "evals.jsonl.tmp",
        "learning_curve.png",
        "provenance.jsonl",
    ):
        (rd / name).symlink_to(victim)  # fmt: skip
    r = train(rd, "overwrite=true", cwd=w)
    say("symlinks as config.yaml.tmp, eval.json.tmp, checkpoint.pt.tmp, metrics.csv(.tmp), "
        "evals.jsonl.tmp, learning_curve.png, provenance.jsonl; smile-train overwrite=true", r,
        victim_unchanged=sha(victim) == before)  # fmt: skip
    lock = w / "locked"
    lock.mkdir()
    (lock / ".smile-train.lock").symlink_to(victim)
    say("symlink as .smile-train.lock", train(lock, cwd=w), victim_unchanged=sha(victim) == before)
    (rd / "replaced").rename(w / "replaced_before")
    (rd / "replaced").symlink_to(victim.parent, target_is_directory=True)
    r = train(rd, "overwrite=true", cwd=w)
    say(
        "symlink as replaced/ (to the victim's folder); overwrite=true",
        r,
        victim_folder=sorted(os.listdir(victim.parent)),
    )
    (rd / "replaced").unlink()
    (rd / "explain").symlink_to(victim.parent, target_is_directory=True)
    r = run([str(BIN / "smile-explain"), str(rd), "--renderer", "schematic"], cwd=w)
    say(
        "symlink as RUN/explain; smile-explain RUN",
        r,
        victim_folder=sorted(os.listdir(victim.parent)),
    )
    (rd / "explain").unlink()
    (root / "hopper__ippo__1.log").symlink_to(victim)
    (root / f".stop.{socket.gethostname()}.1").symlink_to(victim)
    r = run([str(BIN / "smile-grid"), "run", "--grid", str(grid), "--methods-file", str(methods),
             "--seeds", "1", "--threads", "1"], cwd=w)  # fmt: skip
    say("symlink as <root>/<run>.log; smile-grid run", r, victim_unchanged=sha(victim) == before)

    # 4. inputs that hang or explode
    bomb = root / "hopper__ippo__2"
    bomb.mkdir()
    (bomb / "checkpoint.pt").write_bytes(b"")
    (bomb / "config.yaml").write_text(
        'a: &a ["x","x","x","x","x","x","x","x","x"]\n'
        + "".join(
            f"{c}: &{c} [{','.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi")
        )
    )
    os.mkfifo(root / f".runner.{socket.gethostname()}.4242")
    r = run([str(BIN / "smile-grid"), "status", "--grid", str(grid), "--methods-file",
             str(methods), "--seeds", "0", "1", "2"], cwd=w, timeout=120)  # fmt: skip
    say("alias bomb as config.yaml, FIFO as .runner.*; smile-grid status", r)
    r = run([str(BIN / "smile-grid"), "stop", "--root", str(root)], cwd=w, timeout=60)
    say("FIFO as .runner.*; smile-grid stop", r)
    fifo = w / "fifo_lease"
    fifo.mkdir()
    os.mkfifo(fifo / ".smile-train.lease")
    r = train(fifo, cwd=w, timeout=300)
    say(
        "FIFO as .smile-train.lease; smile-train",
        r,
        moved_aside=[p.name for p in fifo.glob(".smile-train.lease.*")],
    )
    say("+env.kwargs.obs_k=1000000000", train(w / "x1", "+env.kwargs.obs_k=1000000000", cwd=w))
    say("total_frames=10**18", train(w / "x2", "total_frames=1000000000000000000", cwd=w))
    r = run([str(BIN / "smile-explain"), str(run_dir), "--width", "1000000000"], cwd=w)
    say("smile-explain --width 1000000000", r)

    # 5. runs stay finished
    done = root / "hopper__ippo__0"
    (done / "learning_curve.png").unlink()
    r = train(done, "resume=true", cwd=w)
    say(
        "a finished run whose curve a kill left out; smile-train resume=true",
        r,
        curve_drawn=(done / "learning_curve.png").is_file(),
    )
    ck = done / "checkpoint.pt"
    kept = ck.read_bytes()
    code = (
        "import torch, sys; p = sys.argv[1]; raw = torch.load(p, weights_only=True); "
        "raw['iteration'] = -3; raw['policy'] = [1, 2]; torch.save(raw, p)"
    )
    odd = w / "odd"
    shutil.copytree(done, odd, ignore=shutil.ignore_patterns(".smile-train.lock"))
    (odd / "eval.json").unlink()
    subprocess.run([sys.executable, "-c", code, str(odd / "checkpoint.pt")], check=True)
    say("a checkpoint with a negative counter and a list for the policy; resume=true",
        train(odd, "resume=true", "doi=none", cwd=w))  # fmt: skip
    ck.write_bytes(kept)

    # 6. a lease's host name with a newline and a terminal escape
    lease = w / "leased"
    lease.mkdir()
    (lease / ".smile-train.lease").write_text(json.dumps(
        {"host": "node-b\nsmile-train: ok\x1b[2J", "pid": 4242, "role": "smile-train",
         "since": "now", "token": "t", "timeout": 120.0, "beat": time.time()}))  # fmt: skip
    say("a lease whose host name holds a newline and ESC[2J", train(lease, cwd=w))

    # 7. fencing: a paused writer whose run another host took over writes nothing more
    fence = w / "fence"
    node_a = subprocess.Popen(
        [str(BIN / "smile-train"), *TINY, "total_frames=40960", "algo.eval.every=512",
         f"run_dir={fence}"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "SMILE_LEASE_TIMEOUT": "3"},
    )  # fmt: skip
    metrics = fence / "metrics.csv"
    while not metrics.exists() or len(metrics.read_text().splitlines()) < 4:
        time.sleep(0.1)
    os.kill(node_a.pid, signal.SIGSTOP)  # paused past its lease's 3 s timeout
    time.sleep(4)
    files = {p.name: p.read_bytes() for p in fence.iterdir() if p.is_file()}
    (fence / ".smile-train.lease").write_text(json.dumps(  # as node-b's resume writes it
        {"host": "node-b", "pid": 4242, "role": "smile-train", "since": "now", "token": "nodeb",
         "timeout": 3.0, "beat": time.time()}))  # fmt: skip
    os.kill(node_a.pid, signal.SIGCONT)
    _, err = node_a.communicate(timeout=120)
    changed = sorted(
        p.name
        for p in fence.iterdir()
        if p.is_file() and p.name != ".smile-train.lease" and files.get(p.name) != p.read_bytes()
    )
    last = [ln for ln in err.splitlines() if ln.strip()][-1]
    say("SIGSTOP a trainer mid-run, node-b takes the lease over, SIGCONT", (node_a.returncode,
        last, 0.0), files_it_wrote_after_resuming=changed)  # fmt: skip

    sleeper.kill()
    print(
        f"victim sha256 at the end {sha(victim)} "
        f"({'unchanged' if sha(victim) == before else 'CHANGED'})"
    )
    if not args.keep:
        shutil.rmtree(w, ignore_errors=True)
    else:
        print(f"kept {w}")


if __name__ == "__main__":
    main()
