"""Compare two sets of runs from ``tools/numerics/run_set.sh``: ``eval.json`` byte for byte and
``metrics.csv`` row for row, every column but the wall-clock ones.

    python tools/numerics/compare.py BEFORE AFTER     # exit 1 if any run differs
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

WALL_CLOCK = {"time", "charts/SPS", "time/collect", "time/update"}


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k not in WALL_CLOCK} for r in csv.DictReader(f)]


def main(a: Path, b: Path) -> int:
    names = sorted(p.name for p in a.iterdir() if p.is_dir())
    bad = 0
    for name in names:
        ea, eb = (a / name / "eval.json").read_text(), (b / name / "eval.json").read_text()
        ra, rb = _rows(a / name / "metrics.csv"), _rows(b / name / "metrics.csv")
        same = ea == eb and ra == rb
        bad += not same
        print(
            f"{name:18s} eval.json {'identical' if ea == eb else 'DIFFERS'}; metrics.csv "
            f"{len(ra)} rows {'identical' if ra == rb else 'DIFFER'} (wall-clock columns aside); "
            f"mean {json.loads(ea)['mean']:.6f}"
        )
    print(f"{bad} of {len(names)} runs differ")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main(Path(sys.argv[1]), Path(sys.argv[2])))
