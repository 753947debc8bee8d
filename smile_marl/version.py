"""The package's version (``smile_marl.__version__``), in a module of its own so that every layer
may record it without importing the package's top level."""

__version__ = "0.2.0"
