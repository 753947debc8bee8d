"""The extras' pins keep together only what works together (setup.cfg, as pip reads it)."""

from __future__ import annotations

import configparser
from pathlib import Path

from packaging.requirements import Requirement
from packaging.version import Version

SETUP = Path(__file__).resolve().parents[1] / "setup.cfg"


def _extra(name: str) -> dict[str, Requirement]:
    cfg = configparser.ConfigParser()
    cfg.read(SETUP)
    lines = cfg["options.extras_require"][name].splitlines()
    reqs = [
        Requirement(ln.strip()) for ln in lines if ln.strip() and not ln.strip().startswith("#")
    ]
    return {r.name: r for r in reqs}


def test_ray_never_resolves_with_a_torchrl_its_collector_fails_on() -> None:
    ray, torchrl = _extra("ray"), _extra("torchrl")
    assert Version("0.11.0") in torchrl["torchrl"].specifier  # BenchMARL 1.5.2's torchrl
    assert Version("0.11.0") not in ray["torchrl"].specifier  # but never together with Ray
    both = ray["torchrl"].specifier & torchrl["torchrl"].specifier
    assert [v for v in ("0.11.0", "0.14.0", "0.15.0", "0.15.2") if Version(v) in both] == [
        "0.15.0", "0.15.2",
    ]  # fmt: skip
    assert ray["tensordict"].specifier == _extra("train")["tensordict"].specifier


def test_the_installed_versions_sit_inside_the_pins_they_were_tested_at() -> None:
    from importlib import metadata

    for extra in ("ray", "train"):
        for name, req in _extra(extra).items():
            try:
                have = metadata.version(name)
            except metadata.PackageNotFoundError:
                continue
            assert Version(have) in req.specifier, (extra, name, have, str(req.specifier))
