"""Type stubs of the compiled module ``ftw._ftw`` (re-exported by ``ftw``)."""

from collections.abc import Callable, Iterator, Mapping, Sequence
from os import PathLike
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

__version__: str

TaskName = Literal["planar-position", "planar-pose", "spatial-position", "spatial-pose"]
JobStateName = Literal["queued", "running", "succeeded", "failed", "cancelled", "unknown"]

class SpecError(ValueError):
    """A robot or job description that cannot be used.

    ``field`` is the field path the CLI names (``joint[2].limits``; ``None``
    for syntax and read errors), ``message`` the one line the CLI prints.
    """

    field: str | None
    message: str

class FarmError(RuntimeError):
    """A farm call that failed: ``code`` is the gRPC status name
    (``NOT_FOUND``, ``INVALID_ARGUMENT``, ``UNAUTHENTICATED``,
    ``UNAVAILABLE``, ...), ``message`` what the coordinator said. Connection
    and TLS problems have the code ``UNAVAILABLE`` and name the setting."""

    code: str
    message: str
    field: str | None

class Robot:
    """A serial robot: a DH table (standard or modified), artificial joint
    limits, a task kind and the failure-prone joints.

    ``Robot(source)`` takes a robot file path (TOML or JSON) or a dict with
    the robot file's fields (``task``, ``joint``, ...). Angles in files and
    dicts are degrees, lengths metres; ``fk`` takes radians.
    """

    def __init__(self, source: str | PathLike[str] | Mapping[str, Any]) -> None: ...
    @staticmethod
    def from_file(path: str | PathLike[str]) -> Robot: ...
    @staticmethod
    def from_dict(fields: Mapping[str, Any]) -> Robot: ...
    @staticmethod
    def from_text(text: str, format: Literal["toml", "json"] = "toml") -> Robot: ...
    @staticmethod
    def from_urdf(source: str | PathLike[str], *, task: TaskName) -> Robot:
        """A robot from a URDF serial chain of revolute joints: ``source`` a
        path or the URDF text (a ``str`` starting with ``<``), ``task`` the
        task kind (URDF names none). Axes become a standard DH table, limits
        come from ``<limit lower upper>`` (radians), every joint may fail; a
        prismatic or mimic joint, or a branch, is a ``SpecError`` naming the
        joint."""
    @staticmethod
    def from_dh(
        table: Sequence[Sequence[float]] | Sequence[Mapping[str, Any]],
        *,
        task: TaskName,
        convention: Literal["standard", "modified"] = "standard",
        limits: Sequence[Sequence[float] | None] | None = None,
        offsets: Sequence[float] | None = None,
        failure_prone: Sequence[int] | None = None,
        name: str | None = None,
        grid: float | None = None,
        orientations: int | None = None,
    ) -> Robot:
        """A robot from a DH table: rows ``(alpha_deg, a, d)`` (modified:
        ``(alpha_{i-1}, a_{i-1}, d_i)``) or dicts with the robot file's joint
        keys (``alpha``, ``l``, ``d``, ``offset``, ``limits``); ``limits`` in
        degrees, one ``[lo, hi]`` or ``None`` (unrestricted) per joint."""

    @property
    def name(self) -> str | None: ...
    @property
    def task(self) -> TaskName: ...
    @property
    def convention(self) -> Literal["standard", "modified"]: ...
    @property
    def joints(self) -> int: ...
    @property
    def degree_of_redundancy(self) -> int: ...
    @property
    def reach(self) -> float: ...
    @property
    def failure_prone(self) -> list[int]:
        """1-based joint numbers."""

    @property
    def limits(self) -> list[tuple[float, float] | None]:
        """Per joint ``(lo, hi)`` in degrees as written, ``None`` when unrestricted."""

    @property
    def grid(self) -> float:
        """The robot's default estimator grid (its ``[estimator]`` table or the task's default)."""

    @property
    def orientations(self) -> int: ...
    def fk(self, q: Sequence[float] | npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The table's own forward kinematics (offsets and convention as
        written): the 4x4 homogeneous end-effector frame for joint angles
        ``q`` in radians, one per joint."""

    def to_dict(self) -> dict[str, Any]:
        """The robot file's fields (degrees), as ``Robot.from_dict`` takes them."""

    def to_toml(self) -> str: ...
    def to_urdf(self) -> str:
        """The robot as a URDF serial chain (what ``ftw urdf`` writes)."""
    def __repr__(self) -> str: ...

class WorkspaceGrid:
    """The failure-tolerant and unrestricted workspaces on a plottable grid.

    ``kind`` is ``"r-z"`` for spatial tasks (the half-plane through the
    joint-1 axis; ``tolerant`` is the share of the full turn about joint 1
    that is failure tolerant, averaged over the orientation samples) and
    ``"x-y"`` for planar tasks (the plane; ``tolerant`` is the share of the
    orientation samples that are failure tolerant at that point).
    ``tolerant[i, j]`` and ``reachable[i, j]`` belong to ``(x[j], y[i])``:
    pass ``origin="lower", extent=grid.extent`` to ``matplotlib.imshow``.
    """

    kind: Literal["r-z", "x-y"]
    x: npt.NDArray[np.float64]
    y: npt.NDArray[np.float64]
    tolerant: npt.NDArray[np.float64]
    reachable: npt.NDArray[np.float64]
    extent: tuple[float, float, float, float]
    cell_side: float
    x_label: str
    y_label: str

class Points:
    """Every task point of the estimate, as parallel arrays in grid order
    (cell, then orientation sample)."""

    cell: npt.NDArray[np.int64]
    r: npt.NDArray[np.float64]
    z: npt.NDArray[np.float64]
    phi: npt.NDArray[np.float64]
    reachable: npt.NDArray[np.bool_]
    tolerant: npt.NDArray[np.float64]
    """``|B(c)| / 2 pi``: the failure-tolerant share of the turn about joint 1."""

class Estimate:
    """One evaluation, with the keys of ``ftw evaluate --json``."""

    s_f: float
    s_0max: float
    ratio: float
    units: str
    grid: float
    cell_side: float
    cells: int
    orientations: int
    task_points: int
    task: TaskName
    joints: int
    reach: float
    name: str | None
    seconds: float
    """Wall time of the estimator call, measured inside Rust."""
    threads: int
    estimator: dict[str, Any]
    @property
    def map(self) -> WorkspaceGrid | None:
        """The plottable grid (``None`` with ``evaluate(..., map=False)``)."""

    @property
    def points(self) -> Points | None: ...
    def to_dict(self) -> dict[str, Any]:
        """The fields of ``ftw evaluate --json`` (``robot`` is the file path
        when the robot came from a file, else its name)."""

def evaluate(
    robot: Robot | str | PathLike[str] | Mapping[str, Any],
    *,
    grid: float | None = None,
    orientations: int | None = None,
    orientation_seed: int | None = None,
    threads: int | None = None,
    map: bool = True,
    max_points: int | None = None,
    progress: bool | Callable[[dict[str, Any]], object] | None = None,
) -> Estimate:
    """``S_F`` and ``S_0max`` as ``ftw evaluate`` computes them (bit for bit).
    ``grid``, ``orientations`` and ``orientation_seed`` override the robot's
    ``[estimator]`` settings like the flags of the same names.
    Releases the GIL while it runs; ``threads`` defaults to one per core.
    Before it starts, an evaluation of more than ``max_points`` task points
    (default 4,000,000, about 640 MB) raises ``SpecError`` (field ``grid``)
    with the estimated points, memory and time, as ``ftw evaluate
    --max-points`` does. ``progress=True`` shows a bar (tqdm if installed);
    a callable receives ``{"phase": "evaluate", "done", "total",
    "elapsed"}`` a few times a second."""

class Design:
    """A finished design: what ``ftw design`` writes, in memory."""

    ratio: float
    """result.json's ``ratio``: S_F / S_0max of ``best`` as written to best.toml."""
    best: Robot
    history: list[dict[str, float]]
    """Per generation: ``generation``, ``best``, ``mean``."""
    result: dict[str, Any]
    """result.json, parsed."""
    files: dict[str, str]
    """``result.json``, ``best.toml``, ``best.urdf``, ``convergence.svg``: byte-identical to ``ftw design``'s."""
    stop: Literal["max-generations", "stalled"]
    evaluations: int
    seconds: float
    threads: int
    def write(self, out: str | PathLike[str]) -> None:
        """Writes ``files`` into the directory ``out`` (created if missing)."""

def design(
    job: str | PathLike[str] | Mapping[str, Any] | None = None,
    *,
    progress: bool | Callable[[dict[str, Any]], object] | None = None,
    threads: int | None = None,
    out: str | PathLike[str] | None = None,
    resume: str | PathLike[str] | None = None,
    force: bool = False,
) -> Design:
    """Runs the embedded designer on a job file path or a dict of its fields.

    ``progress`` is called on the calling thread after every generation with
    ``{"phase": "search", "generation", "max_generations", "best", "mean",
    "run_best", "evaluations", "elapsed", "eta_seconds"}`` and once with
    ``{"phase": "refining", ...}`` (``elapsed``: seconds since the call
    started; ``generation`` counts from 1; ``eta_seconds``: the whole run's
    time left, ``(fewest, most)`` seconds, or None before there is a pace);
    ``progress=True`` shows a bar instead (tqdm if installed);
    an exception it raises stops the run and propagates. The GIL is released
    while the GA runs; Ctrl-C (SIGINT) stops it within a second with
    ``KeyboardInterrupt``.

    With ``out``, the run keeps its directory as ``ftw design --out`` does:
    the job's copy, ``state.json`` after every generation, the files at the
    end; a directory holding another job's run or result raises
    ``FileExistsError`` unless ``force=True``. ``resume=DIR`` (instead of ``job``) continues an interrupted run in
    ``DIR`` from its last finished generation, to the files an uninterrupted
    run gives."""

def load_job(job: str | PathLike[str] | Mapping[str, Any]) -> dict[str, Any]:
    """Validates a job (path or dict) and returns its fields; raises SpecError."""

class Client:
    """A farm client (the same Rust client as the ``ftw`` commands).

    ``url`` defaults to ``FTW_COORDINATOR`` or ``http://127.0.0.1:50051``;
    ``token`` to ``FTW_TOKEN``; ``ca`` (a PEM file, for ``https``) to ``FTW_TLS_CA``.
    Every call raises FarmError on failure (a job file that cannot be read
    raises SpecError before anything is sent). Blocking calls release the
    GIL and honour Ctrl-C.
    """

    def __init__(
        self,
        url: str | None = None,
        *,
        token: str | None = None,
        ca: str | PathLike[str] | None = None,
        timeout: float = 30.0,
    ) -> None: ...
    @property
    def url(self) -> str: ...
    def health(self) -> bool: ...
    def submit(self, job: str | PathLike[str] | Mapping[str, Any]) -> str:
        """Submits a job (a job file path, or a dict of its fields); returns its id."""

    def job(self, id: str) -> dict[str, Any]:
        """``id``, ``name``, ``state`` (``"queued"`` ... ``"cancelled"``), ``seed``,
        ``generations_done``, ``max_generations``, ``best_fitness`` (the search's,
        at the job's grid), ``error``, ``created_unix``, ``updated_unix``,
        ``evaluations``, ``ratio`` (the design's verified ratio, result.json
        ``"ratio"``; ``None`` until it succeeded) and ``verification`` (its
        fidelity, e.g. ``"grid 0.05"``)."""

    def jobs(self) -> list[dict[str, Any]]: ...
    def cancel(self, id: str) -> dict[str, Any]: ...
    def watch(self, id: str) -> Iterator[dict[str, Any]]:
        """The job's events as they come: ``{"type": "generation", "generation",
        "max_generations", "best", "mean", "run_best"}``, ``{"type": "refining"}``
        and last ``{"type": "finished", "job": {...}}``."""

    def result(self, id: str, out: str | PathLike[str] | None = None) -> dict[str, bytes]:
        """The finished job's files (name -> content), as ``ftw result`` writes them;
        also written into ``out`` when given."""

class Watch(Iterator[dict[str, Any]]):
    def __iter__(self) -> Watch: ...
    def __next__(self) -> dict[str, Any]: ...
