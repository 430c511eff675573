"""FTW from Python: failure-tolerant workspaces of redundant robot arms.

The estimator (``evaluate``), the embedded designer (``design``) and the farm
client (``Client``) of the Rust crates, compiled into ``ftw._ftw``. See
docs/python.md for a worked example.

>>> import ftw
>>> robot = ftw.Robot("examples/t1.toml")
>>> est = ftw.evaluate(robot)
>>> est.ratio  # doctest: +SKIP
"""

from ._ftw import (
    Client,
    Design,
    Estimate,
    FarmError,
    Points,
    Robot,
    SpecError,
    Watch,
    WorkspaceGrid,
    __version__,
    design,
    evaluate,
    load_job,
)

__all__ = [
    "Client",
    "Design",
    "Estimate",
    "FarmError",
    "Points",
    "Robot",
    "SpecError",
    "Watch",
    "WorkspaceGrid",
    "__version__",
    "design",
    "evaluate",
    "load_job",
]
