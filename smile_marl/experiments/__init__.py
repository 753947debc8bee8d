"""The comparison grid (``smile-grid``): runs of ``smile-train`` over methods × robots × seeds
(:mod:`~smile_marl.experiments.grid`) and their aggregation with bootstrap confidence intervals
(:mod:`~smile_marl.experiments.report`). Needs the torchrl extra."""
