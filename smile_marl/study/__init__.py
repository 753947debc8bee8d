"""The fresh-seed study of SMILE against its controls (docs/study/PREREGISTRATION.md).

``random_returns``: the uniform-random policy's returns that normalise the study's scores.
"""
