"""The study tool: a pre-registered study of smile_marl's methods, from its own file to its report.

A study is a folder: its ``study.yml`` (design, hypotheses, decision rules: :mod:`.spec`),
``REGISTRATION.md`` (the registered commit) and the exported run records (``runs/*.json``).
``python -m smile_marl.study check | export | results | report | compare`` (:mod:`.cli`);
``docs/study`` is the first registered study. ``random_returns``: the uniform-random policy's
returns that normalise a study's scores.
"""
