"""lcw's version, ``lcw.__version__``: what a cached gait family and a sweep's rows record as the version
that made them. A module of its own, so that no module of lcw imports the package's ``__init__``."""

__version__ = "0.1.0"
