"""ftw.evaluate and ftw.Robot against the ``ftw`` CLI and independent kinematics.

Every example robot is evaluated by both, and the sizes must agree bit for bit
(``==`` on the floats json parses: serde_json writes the shortest exact form,
so equal text means equal f64).
"""

from __future__ import annotations

import functools
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from conftest import EXAMPLES, REPO, cli_error, cli_json, read_toml

ROBOTS = sorted(
    [*EXAMPLES.glob("*.toml"), *(EXAMPLES / "arms").glob("*.toml"), *(EXAMPLES / "special").glob("*.toml")]
)

# The 6D (spatial-pose) robots take 10-60 s each at their defaults (200
# orientations, grid 0.04) on the 2-core machine, on each side: twice that per
# robot would be 10+ minutes. Bit identity does not depend on the settings, so
# both sides get the same reduced settings (4 orientation samples, grid 0.08:
# about 1/400 of the work), which still runs the whole 6D route (wrist
# decomposition or general 6R) through the same code.
REDUCED = {"orientations": 4, "grid": 0.08}

SIZE_KEYS = [
    "s_f",
    "s_0max",
    "ratio",
    "cells",
    "orientations",
    "task_points",
    "grid",
    "cell_side",
    "units",
    "task",
    "joints",
    "reach",
]


def settings_for(path: Path) -> dict:
    """The keyword arguments both sides get: the defaults, or REDUCED for 6D robots."""
    return dict(REDUCED) if read_toml(path)["task"] == "spatial-pose" else {}


def rel(path: Path) -> str:
    return str(path.relative_to(REPO))


@functools.lru_cache(maxsize=None)
def cli_result(path: Path) -> dict:
    kw = settings_for(path)
    flags = []
    if "orientations" in kw:
        flags += ["--orientations", str(kw["orientations"])]
    if "grid" in kw:
        flags += ["--grid", str(kw["grid"])]
    return cli_json("evaluate", path, *flags)


@functools.lru_cache(maxsize=None)
def py_result(path: Path):
    import ftw

    return ftw.evaluate(str(path), **settings_for(path))


@pytest.mark.parametrize("path", ROBOTS, ids=rel)
def test_sizes_equal_cli_bit_for_bit(ftw, path):
    want = cli_result(path)
    est = py_result(path)
    assert isinstance(est, ftw.Estimate)
    for key in SIZE_KEYS:
        got = getattr(est, key)
        assert got == want[key], f"{key}: ftw.evaluate {got!r} != CLI {want[key]!r}"
        assert type(got) is type(want[key]), f"{key}: type {type(got)} != {type(want[key])}"
    assert est.name == want["name"]
    assert est.estimator == want["estimator"]
    assert isinstance(est.seconds, float) and est.seconds > 0
    assert isinstance(est.threads, int) and est.threads >= 1


@pytest.mark.parametrize("path", ROBOTS, ids=rel)
def test_to_dict_has_the_cli_json_keys(ftw, path):
    want = cli_result(path)
    got = py_result(path).to_dict()
    assert set(got) == set(want), (
        f"keys only in to_dict: {sorted(set(got) - set(want))}, "
        f"only in the CLI json: {sorted(set(want) - set(got))}"
    )
    for key in want:
        if key in ("seconds", "threads", "robot"):
            continue
        assert got[key] == want[key], f"{key}: to_dict {got[key]!r} != CLI {want[key]!r}"
    # `robot` is the file path as given (both sides got the same absolute path).
    assert got["robot"] == str(path) == want["robot"]
    assert isinstance(got["seconds"], float) and got["seconds"] > 0
    assert isinstance(got["threads"], int) and got["threads"] >= 1


def test_one_6d_arm_at_its_default_settings(ftw):
    """The iiwa 7 at the defaults (200 orientation samples, grid 0.04): about 5 s a side,
    the cheapest 6D arm, so the default orientation sampling is compared once too."""
    path = EXAMPLES / "arms" / "kuka-iiwa7-r800.toml"
    want = cli_json("evaluate", path)
    assert want["orientations"] == 200
    est = ftw.evaluate(path, map=False)
    for key in SIZE_KEYS:
        assert getattr(est, key) == want[key], key


@pytest.mark.parametrize("name", ["p3b.toml", "t1.toml", "p4.toml"])
def test_map_false_and_robot_object_give_the_same_sizes(ftw, name):
    path = EXAMPLES / name
    want = cli_result(path)
    robot = ftw.Robot(path)
    for est in (ftw.evaluate(path, map=False), ftw.evaluate(robot), ftw.evaluate(robot, threads=1)):
        for key in SIZE_KEYS:
            assert getattr(est, key) == want[key], key
    assert ftw.evaluate(path, map=False).map is None
    # A robot that did not come from a file: `robot` is its name.
    assert ftw.evaluate(robot.to_dict()).to_dict()["robot"] == want["name"]


def test_settings_override_equals_cli_flags(ftw):
    path = EXAMPLES / "p4.toml"
    want = cli_json("evaluate", path, "--grid", "0.05", "--orientations", "7")
    est = ftw.evaluate(path, grid=0.05, orientations=7)
    for key in SIZE_KEYS:
        assert getattr(est, key) == want[key], key
    assert est.estimator == want["estimator"]


def test_orientation_seed_equals_the_cli_flag(ftw):
    path = EXAMPLES / "arm7.toml"
    flags = ("--grid", "0.25", "--orientations", "4", "--orientation-seed", "5")
    want = cli_json("evaluate", path, *flags)
    est = ftw.evaluate(path, grid=0.25, orientations=4, orientation_seed=5)
    for key in SIZE_KEYS:
        assert getattr(est, key) == want[key], key
    assert est.estimator == want["estimator"]
    assert est.estimator["orientation_seed"] == 5


# --- the plottable grid and the task points ---------------------------------


def check_grid(est, kind: str):
    g = est.map
    assert isinstance(g, type(est.map)) and g is not None
    assert g.kind == kind
    assert g.x.ndim == 1 and g.y.ndim == 1
    assert g.tolerant.shape == (len(g.y), len(g.x)) == g.reachable.shape
    assert g.tolerant.dtype == np.float64 and g.reachable.dtype == np.float64
    for name in ("tolerant", "reachable"):
        a = getattr(g, name)
        assert a.min() >= 0 and a.max() <= 1, f"{name} outside [0, 1]: [{a.min()!r}, {a.max()!r}]"
    assert np.all(np.diff(g.x) > 0) and np.all(np.diff(g.y) > 0)
    np.testing.assert_allclose(np.diff(g.x), g.cell_side, rtol=1e-9)
    np.testing.assert_allclose(np.diff(g.y), g.cell_side, rtol=1e-9)
    x0, x1, y0, y1 = g.extent
    h = g.cell_side
    assert x0 <= g.x[0] <= x0 + h + 1e-12 and x1 - h - 1e-12 <= g.x[-1] <= x1
    assert y0 <= g.y[0] <= y0 + h + 1e-12 and y1 - h - 1e-12 <= g.y[-1] <= y1
    assert isinstance(g.x_label, str) and g.x_label and isinstance(g.y_label, str) and g.y_label
    assert g.tolerant.any(), "W_F is not empty for this robot"
    return g


def check_points(est):
    p = est.points
    assert p is not None
    n = len(p.cell)
    for name in ("r", "z", "phi", "reachable", "tolerant"):
        assert len(getattr(p, name)) == n, name
    assert p.cell.dtype == np.int64 and p.reachable.dtype == np.bool_
    assert p.tolerant.dtype == np.float64
    assert p.tolerant.min() >= 0 and p.tolerant.max() <= 1, (
        f"points.tolerant outside [0, 1]: [{p.tolerant.min()!r}, {p.tolerant.max()!r}]"
    )
    assert np.all(np.diff(p.cell) >= 0), "grid order: cell, then orientation sample"
    return p


def test_planar_position_grid_and_points(ftw):
    est = ftw.evaluate(EXAMPLES / "p3b.toml")
    g = check_grid(est, "x-y")
    # Position task: every tolerant point is reachable.
    assert np.all(g.tolerant <= g.reachable + 1e-12)
    p = check_points(est)
    assert len(p.cell) == est.task_points
    assert np.all(p.tolerant[~p.reachable] == 0)


def test_planar_pose_grid_and_points(ftw):
    est = ftw.evaluate(EXAMPLES / "p4.toml")
    g = check_grid(est, "x-y")
    p = check_points(est)
    assert len(p.cell) == est.task_points
    assert np.all(p.tolerant[~p.reachable] == 0)


@pytest.mark.parametrize("name", ["t1.toml", "spatial5.toml"])
def test_spatial_position_grid_and_points(ftw, name):
    est = ftw.evaluate(EXAMPLES / name)
    g = check_grid(est, "r-z")
    assert np.all(g.x >= 0), "the half-plane r >= 0"
    # W_F is inside W_0: the tolerant share of a turn is at most the reachable share.
    assert np.all(g.tolerant <= g.reachable + 1e-12)
    p = check_points(est)
    assert len(p.cell) == est.task_points
    unreachable = ~p.reachable
    assert unreachable.any() and p.reachable.any()
    assert p.tolerant[unreachable].mean() == 0


@pytest.mark.parametrize("name", ["arm7.toml", "arm7-general.toml"])
def test_spatial_pose_grid_and_points(ftw, name):
    est = ftw.evaluate(EXAMPLES / name, **REDUCED)
    g = check_grid(est, "r-z")
    assert np.all(g.tolerant <= g.reachable + 1e-12)
    p = check_points(est)
    assert len(p.cell) == est.task_points == est.cells * est.orientations
    assert np.all(p.tolerant[~p.reachable] == 0)


# --- kinematics --------------------------------------------------------------


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def tx(a):
    t = np.eye(4)
    t[0, 3] = a
    return t


def tz(d):
    t = np.eye(4)
    t[2, 3] = d
    return t


def modified_dh_fk(rows, q):
    """Craig: T = prod Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i + offset_i) Tz(d_i)."""
    t = np.eye(4)
    for row, qi in zip(rows, q):
        alpha = math.radians(row.get("alpha", 0.0))
        offset = math.radians(row.get("offset", 0.0))
        t = t @ rx(alpha) @ tx(row["l"]) @ rz(qi + offset) @ tz(row.get("d", 0.0))
    return t


def standard_dh_fk(rows, q):
    """T = prod Rz(theta_i + offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)."""
    t = np.eye(4)
    for row, qi in zip(rows, q):
        alpha = math.radians(row.get("alpha", 0.0))
        offset = math.radians(row.get("offset", 0.0))
        t = t @ rz(qi + offset) @ tz(row.get("d", 0.0)) @ tx(row["l"]) @ rx(alpha)
    return t


def test_fk_planar_3r_by_hand(ftw):
    rows = read_toml(EXAMPLES / "p3b.toml")["joint"]
    lengths = [r["l"] for r in rows]
    robot = ftw.Robot(EXAMPLES / "p3b.toml")
    rng = np.random.default_rng(1)
    for q in [np.zeros(3), np.array([0.3, -1.2, 2.0]), *rng.uniform(-math.pi, math.pi, (5, 3))]:
        t = robot.fk(q)
        assert t.shape == (4, 4) and t.dtype == np.float64
        cum = np.cumsum(q)
        x = sum(l * math.cos(c) for l, c in zip(lengths, cum))
        y = sum(l * math.sin(c) for l, c in zip(lengths, cum))
        np.testing.assert_allclose(t[:2, 3], [x, y], atol=1e-12)
        assert abs(t[2, 3]) < 1e-12
        np.testing.assert_allclose(t[:3, :3], rz(cum[-1])[:3, :3], atol=1e-12)
        np.testing.assert_allclose(t[3], [0, 0, 0, 1], atol=0)
    # A list works as well as an array.
    np.testing.assert_array_equal(robot.fk([0.3, -1.2, 2.0]), robot.fk(np.array([0.3, -1.2, 2.0])))


def test_fk_franka_panda_modified_dh(ftw):
    path = EXAMPLES / "arms" / "franka-panda.toml"
    rows = read_toml(path)["joint"]
    robot = ftw.Robot(path)
    assert robot.convention == "modified"
    t0 = robot.fk(np.zeros(7))
    np.testing.assert_allclose(t0, modified_dh_fk(rows, np.zeros(7)), atol=1e-12)
    # Franka's published zero pose: the flange at x = 0.088, z = 0.333 + 0.316 + 0.384 - 0.107,
    # pointing down.
    np.testing.assert_allclose(t0[:3, 3], [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107], atol=1e-12)
    np.testing.assert_allclose(t0[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-12)
    rng = np.random.default_rng(7)
    for q in rng.uniform(-math.pi, math.pi, (5, 7)):
        np.testing.assert_allclose(robot.fk(q), modified_dh_fk(rows, q), atol=1e-12)


@pytest.mark.parametrize("name", ["t1.toml", "arms/kinova-gen3-7dof.toml", "arms/kuka-iiwa7-r800.toml"])
def test_fk_standard_dh_with_offsets(ftw, name):
    path = EXAMPLES / name
    rows = read_toml(path)["joint"]
    robot = ftw.Robot(path)
    rng = np.random.default_rng(3)
    for q in [np.zeros(len(rows)), *rng.uniform(-math.pi, math.pi, (5, len(rows)))]:
        np.testing.assert_allclose(robot.fk(q), standard_dh_fk(rows, q), atol=1e-12)


def test_fk_rejects_the_wrong_number_of_angles(ftw):
    robot = ftw.Robot(EXAMPLES / "p3b.toml")
    with pytest.raises((ValueError, TypeError)):
        robot.fk([0.0, 0.0])


NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def test_repr_shows_every_joint_row_of_the_panda(ftw):
    path = EXAMPLES / "arms" / "franka-panda.toml"
    rows = read_toml(path)["joint"]
    text = repr(ftw.Robot(path))
    assert "modified" in text
    lines = text.splitlines()
    for k, row in enumerate(rows, 1):
        want = [row["alpha"], row["l"], row["d"], *row["limits"]]

        def has_row(line):
            numbers = [float(n) for n in NUMBER.findall(line)]
            return all(any(abs(n - w) < 1e-9 for n in numbers) for w in want)

        assert any(has_row(line) for line in lines), f"joint {k} {want} not in repr:\n{text}"


def test_robot_properties(ftw):
    panda = ftw.Robot(EXAMPLES / "arms" / "franka-panda.toml")
    assert panda.name == "Franka Emika Panda"
    assert panda.task == "spatial-pose"
    assert panda.joints == 7
    assert panda.degree_of_redundancy == 1
    assert panda.failure_prone == [1, 2, 3, 4, 5, 6, 7]
    assert panda.limits[3] == (-176.0, -4.0)
    p3b = ftw.Robot(EXAMPLES / "p3b.toml")
    assert p3b.limits == [None, (-53.1301, 126.8699), (106.2602, 106.2602)]
    assert p3b.convention == "standard"
    assert p3b.degree_of_redundancy == 1
    assert p3b.grid == 0.04
    assert p3b.reach == cli_result(EXAMPLES / "p3b.toml")["reach"]
    p4 = ftw.Robot(EXAMPLES / "p4-f23.toml")
    assert p4.failure_prone == [2, 3]
    assert p4.orientations == 25


def test_from_dh_equals_the_file(ftw):
    want = cli_result(EXAMPLES / "p3b.toml")
    robot = ftw.Robot.from_dh(
        [(0.0, 0.5, 0.0), (0.0, 1.25, 0.0), (0.0, 1.25, 0.0)],
        task="planar-position",
        limits=[None, (-53.1301, 126.8699), (106.2602, 106.2602)],
        name="P3b",
    )
    assert robot.joints == 3 and robot.task == "planar-position"
    est = ftw.evaluate(robot)
    for key in SIZE_KEYS:
        assert getattr(est, key) == want[key], key
    file_robot = ftw.Robot(EXAMPLES / "p3b.toml")
    q = [0.4, -0.3, 1.1]
    np.testing.assert_array_equal(robot.fk(q), file_robot.fk(q))


def test_from_dh_with_failure_prone_and_settings_equals_the_file(ftw):
    want = cli_result(EXAMPLES / "p4-f23.toml")
    robot = ftw.Robot.from_dh(
        [(0, 1.14, 0), (0, 1.24, 0), (0, 1.14, 0), (0, 0.48, 0)],
        task="planar-pose",
        limits=[None, (90.0, 143.0), (90.0, 143.0), None],
        failure_prone=[2, 3],
        orientations=25,
        grid=0.04,
        name="P4-F23",
    )
    assert robot.failure_prone == [2, 3] and robot.orientations == 25
    est = ftw.evaluate(robot)
    for key in SIZE_KEYS:
        assert getattr(est, key) == want[key], key


def test_from_dh_with_offsets_equals_the_kinova_file(ftw):
    path = EXAMPLES / "arms" / "kinova-gen3-7dof.toml"
    rows = read_toml(path)["joint"]
    robot = ftw.Robot.from_dh(
        [(r["alpha"], r["l"], r["d"]) for r in rows],
        task="spatial-pose",
        offsets=[r.get("offset", 0.0) for r in rows],
        limits=[tuple(r["limits"]) if "limits" in r else None for r in rows],
    )
    q = np.linspace(-1.2, 0.9, 7)
    np.testing.assert_allclose(robot.fk(q), standard_dh_fk(rows, q), atol=1e-12)
    np.testing.assert_array_equal(robot.fk(q), ftw.Robot(path).fk(q))
    want = cli_result(path)
    est = ftw.evaluate(robot, **REDUCED)
    for key in ("s_f", "s_0max", "cells", "task_points", "cell_side"):
        assert getattr(est, key) == want[key], key


def test_from_dh_modified_rows_equal_the_panda(ftw):
    path = EXAMPLES / "arms" / "franka-panda.toml"
    rows = read_toml(path)["joint"]
    robot = ftw.Robot.from_dh(
        [(r["alpha"], r["l"], r["d"]) for r in rows],
        task="spatial-pose",
        convention="modified",
        limits=[tuple(r["limits"]) for r in rows],
    )
    assert robot.convention == "modified"
    q = np.linspace(-1, 1, 7)
    np.testing.assert_allclose(robot.fk(q), modified_dh_fk(rows, q), atol=1e-12)
    # Dict rows, as the robot file's joint tables.
    robot2 = ftw.Robot.from_dh(rows, task="spatial-pose", convention="modified")
    np.testing.assert_array_equal(robot2.fk(q), robot.fk(q))


def test_dict_text_and_roundtrips_give_the_same_sizes(ftw):
    path = EXAMPLES / "p4.toml"
    want = cli_result(path)
    robots = [
        ftw.Robot.from_file(path),
        ftw.Robot.from_dict(read_toml(path)),
        ftw.Robot(read_toml(path)),
        ftw.Robot.from_text(path.read_text()),
        ftw.Robot.from_text(ftw.Robot(path).to_toml()),
        ftw.Robot.from_dict(ftw.Robot(path).to_dict()),
    ]
    robots.append(ftw.Robot.from_text(json.dumps(read_toml(path)), format="json"))
    for robot in robots:
        est = ftw.evaluate(robot, map=False)
        for key in SIZE_KEYS:
            assert getattr(est, key) == want[key], key


def test_concurrent_evaluations_from_python_threads(ftw):
    """Several evaluations at once from Python threads give the serial results."""
    from concurrent.futures import ThreadPoolExecutor

    names = ["t1.toml", "p4.toml", "planar4.toml", "p3a.toml"]
    serial = {n: ftw.evaluate(EXAMPLES / n, map=False) for n in names}
    with ThreadPoolExecutor(max_workers=4) as pool:
        futures = [(n, pool.submit(ftw.evaluate, EXAMPLES / n, threads=1, map=False)) for n in names * 2]
        parallel = [(n, f.result(timeout=120)) for n, f in futures]
    for n, est in parallel:
        assert est.s_f == serial[n].s_f and est.s_0max == serial[n].s_0max, n


# --- the cost before the work ------------------------------------------------


def test_a_grid_too_fine_for_memory_is_refused_at_once_like_the_cli(ftw):
    """Issue 38: ``grid=0.0001`` on T1 (2 x 10^8 task points, about 32 GB) grew
    past 4 GB in seconds. It is refused before anything is allocated, with the
    estimate and the keyword that raises the bound; the CLI refuses it alike."""
    import time

    path = EXAMPLES / "t1.toml"
    start = time.monotonic()
    with pytest.raises(ftw.SpecError) as e:
        ftw.evaluate(path, grid=0.0001)
    assert time.monotonic() - start < 1.0
    assert e.value.field == "grid"
    message = e.value.message
    assert "200000000 task points, about 32 GB of memory and 2.2 h of CPU" in message, message
    assert "max_points=N" in message, message
    cli_message = cli_error("evaluate", path, "--grid", "0.0001", timeout=10)
    # The same estimate in both (the CLI's names its flag and its threads).
    assert "200000000 task points, about 32 GB of memory and 2.2 h of CPU" in cli_message
    assert "--max-points N" in cli_message


def test_max_points_is_a_bound_either_way_and_an_allowed_job_runs(ftw):
    path = EXAMPLES / "t1.toml"
    # T1 at grid 0.08: 13 x 26 = 338 half-plane cells.
    with pytest.raises(ftw.SpecError) as e:
        ftw.evaluate(path, grid=0.08, max_points=337)
    assert "at most 337 task points" in e.value.message
    est = ftw.evaluate(path, grid=0.08, max_points=338, map=False)
    assert est.task_points == 338
    want = cli_json("evaluate", path, "--grid", "0.08", "--max-points", "338")
    assert est.s_f == want["s_f"] and est.s_0max == want["s_0max"]
    with pytest.raises(ftw.SpecError) as e:
        ftw.evaluate(path, max_points=0)
    assert e.value.field == "max_points"
