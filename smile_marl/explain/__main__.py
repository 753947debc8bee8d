"""``python -m smile_marl.explain RUN_DIR``: the same as ``smile-explain``."""

from smile_marl.explain.cli import main

main()
