"""Bad robots, settings and jobs raise ftw.SpecError naming the field, with the
message the CLI prints for the same file (after its ``error: ``)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from conftest import EXAMPLES, cli_error, read_toml

P3B = read_toml(EXAMPLES / "p3b.toml")
JOB = read_toml(EXAMPLES / "jobs" / "planar3-limits.toml")


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(v)


def to_toml(d: dict) -> str:
    """A minimal TOML writer for robot and job dicts (scalars, arrays, tables, [[joint]])."""
    out, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            tables.append((k, v))
        else:
            out.append(f"{k} = {toml_value(v)}")
    for k, v in tables:
        for t in v if isinstance(v, list) else [v]:
            out.append(f"\n[[{k}]]" if isinstance(v, list) else f"\n[{k}]")
            out.extend(f"{kk} = {toml_value(vv)}" for kk, vv in t.items())
    return "\n".join(out) + "\n"


def bad_robot(change) -> dict:
    d = copy.deepcopy(P3B)
    change(d)
    return d


def bad_job(change) -> dict:
    d = copy.deepcopy(JOB)
    change(d)
    return d


ROBOT_CASES = {
    "joint[2].l": lambda d: d["joint"][1].update(l=99.0),
    "joint[1].limits": lambda d: d["joint"][0].update(limits=[-200.0, 200.0]),
    "task": lambda d: d.update(task="spatial-dance"),
    "joint[3].alpha": lambda d: d["joint"][2].update(alpha=30.0),
    "failure_prone[2]": lambda d: d.update(failure_prone=[1, 7]),
    "estimator.grid": lambda d: d.update(estimator={"grid": 5.0}),
}

JOB_CASES = {
    "ga.population": lambda d: d["ga"].update(population=0),
    "seed": lambda d: d.pop("seed"),
    "joint[2].limits": lambda d: d["joint"][1].update(limits=[-300.0, 300.0]),
    "ga.max_generations": lambda d: d["ga"].update(max_generations=0),
    "total_length": lambda d: d.update(total_length=0.0),
}


def test_spec_error_is_a_value_error(ftw):
    assert issubclass(ftw.SpecError, ValueError)


@pytest.mark.parametrize("field", list(ROBOT_CASES))
def test_bad_robot_dict_names_the_field(ftw, field):
    d = bad_robot(ROBOT_CASES[field])
    with pytest.raises(ftw.SpecError) as e:
        ftw.Robot(d)
    assert e.value.field == field
    assert field in e.value.message
    assert "\n" not in e.value.message
    with pytest.raises(ftw.SpecError) as e2:
        ftw.evaluate(d)
    assert e2.value.field == field
    with pytest.raises(ftw.SpecError) as e3:
        ftw.Robot.from_dict(d)
    assert e3.value.field == field


@pytest.mark.parametrize("field", list(ROBOT_CASES))
def test_bad_robot_file_message_equals_the_cli(ftw, tmp_path, field):
    d = bad_robot(ROBOT_CASES[field])
    path = tmp_path / "bad.toml"
    path.write_text(to_toml(d))
    want = cli_error("evaluate", path)
    with pytest.raises(ftw.SpecError) as e:
        ftw.Robot(path)
    assert e.value.field == field
    assert e.value.message == want
    with pytest.raises(ftw.SpecError) as e2:
        ftw.evaluate(str(path))
    assert e2.value.message == want
    # The dict form says the same after the file's location.
    with pytest.raises(ftw.SpecError) as e3:
        ftw.Robot(d)
    tail = want[want.index(field + ": ") :]
    assert e3.value.message.endswith(tail), (e3.value.message, tail)


def test_bad_json_robot_file_equals_the_cli(ftw, tmp_path):
    d = bad_robot(ROBOT_CASES["joint[2].l"])
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    want = cli_error("evaluate", path)
    with pytest.raises(ftw.SpecError) as e:
        ftw.Robot(path)
    assert e.value.field == "joint[2].l"
    assert e.value.message == want


def test_grid_out_of_range(ftw, ftw_bin):
    robot = ftw.Robot(EXAMPLES / "p3b.toml")
    with pytest.raises(ftw.SpecError) as e:
        ftw.evaluate(robot, grid=5)
    assert e.value.field is not None and "grid" in e.value.field
    assert "grid" in e.value.message and "got 5" in e.value.message
    want = cli_error("evaluate", EXAMPLES / "p3b.toml", "--grid", "5")
    # The CLI names its flag (--grid); the reason after the field is the same.
    assert e.value.message.split(": ", 1)[1] == want.split(": ", 1)[1]
    with pytest.raises(ftw.SpecError) as e:
        ftw.evaluate(EXAMPLES / "p4.toml", orientations=0)
    assert "orientations" in e.value.field


def test_missing_file(ftw, ftw_bin, tmp_path):
    path = tmp_path / "no-such-robot.toml"
    with pytest.raises(ftw.SpecError) as e:
        ftw.Robot(path)
    assert e.value.field is None
    assert str(path) in e.value.message
    assert e.value.message == cli_error("evaluate", path)
    with pytest.raises(ftw.SpecError):
        ftw.evaluate(str(path))


def test_syntax_error(ftw, tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('task = "planar-position"\n[[joint]\nl = 1\n')
    want = cli_error("evaluate", path)
    with pytest.raises(ftw.SpecError) as e:
        ftw.Robot(path)
    assert e.value.field is None
    assert e.value.message == want
    with pytest.raises(ftw.SpecError) as e:
        ftw.Robot.from_text("task = ")
    assert e.value.field is None
    with pytest.raises(ftw.SpecError) as e:
        ftw.Robot.from_text("{", format="json")
    assert e.value.field is None


@pytest.mark.parametrize("field", list(JOB_CASES))
def test_bad_job_dict_names_the_field(ftw, tmp_path, field):
    d = bad_job(JOB_CASES[field])
    with pytest.raises(ftw.SpecError) as e:
        ftw.load_job(d)
    assert e.value.field == field
    with pytest.raises(ftw.SpecError) as e2:
        ftw.design(d)
    assert e2.value.field == field
    # A file with the same fields: the message equals the CLI's.
    path = tmp_path / "bad-job.toml"
    path.write_text(to_toml(d))
    want = cli_error("design", path, "--out", tmp_path / "out")
    with pytest.raises(ftw.SpecError) as e3:
        ftw.load_job(path)
    assert e3.value.field == field
    assert e3.value.message == want
    with pytest.raises(ftw.SpecError) as e4:
        ftw.design(path)
    assert e4.value.message == want
    tail = want[want.index(field + ": ") :]
    assert e.value.message.endswith(tail), (e.value.message, tail)


def test_unknown_job_field(ftw):
    d = bad_job(lambda d: d["ga"].update(populaton=10))
    with pytest.raises(ftw.SpecError) as e:
        ftw.load_job(d)
    assert e.value.field is not None and e.value.field.startswith("ga")
    assert "populaton" in e.value.message


def test_good_job_loads(ftw):
    fields = ftw.load_job(EXAMPLES / "jobs" / "planar3-limits.toml")
    assert isinstance(fields, dict)
    assert fields["seed"] == 1 and fields["task"] == "planar-position"
    assert ftw.load_job(JOB)["seed"] == 1


SHAPE_CASES = [
    # (what, make the bad dict, field)
    ("robot", lambda: bad_robot(lambda d: d["joint"][0].update(foo=3)), "joint[1].foo"),
    ("robot", lambda: bad_robot(lambda d: d["joint"][0].update(l="x")), "joint[1].l"),
    ("job", lambda: bad_job(lambda d: d.pop("seed")), "seed"),
    ("job", lambda: bad_job(lambda d: d["ga"].update(populaton=3)), "ga.populaton"),
]


@pytest.mark.parametrize("what,make,field", SHAPE_CASES, ids=[c[2] for c in SHAPE_CASES])
def test_dict_shape_errors_start_with_the_field(ftw, what, make, field):
    """A dict has no file and no lines: its message starts with the field, as the
    range errors of dicts do (``joint[2].l: must be ...``), not with a location."""
    with pytest.raises(ftw.SpecError) as e:
        (ftw.Robot if what == "robot" else ftw.load_job)(make())
    assert e.value.field == field
    assert e.value.message.startswith(field + ": "), e.value.message
