"""``python -m smile_marl.experiments``: the same as ``smile-grid``."""

from smile_marl.experiments.cli import main

main()
