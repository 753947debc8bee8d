"""``python -m smile_marl.study``: export the study's runs and derive its results table."""

from smile_marl.study.cli import main

main()
