"""What a notebook user meets (issue 38): ``help(ftw.design)`` and
``help(ftw.evaluate)`` name every parameter, progress events carry the elapsed
time, ``progress=True`` shows a display, and ``ftw.design(out=DIR)`` refuses a
directory holding another job's result unless ``force=True``, as the CLI does."""

from __future__ import annotations

import pydoc

import pytest

from conftest import EXAMPLES, cli

JOB = EXAMPLES / "jobs" / "planar3-limits.toml"


@pytest.mark.parametrize(
    "name, params",
    [
        ("evaluate", ["robot", "grid", "orientations", "orientation_seed", "threads", "map", "max_points", "progress"]),
        ("design", ["job", "progress", "threads", "out", "resume", "force"]),
    ],
)
def test_docstrings_name_every_parameter(ftw, name, params):
    fn = getattr(ftw, name)
    text = pydoc.render_doc(fn, renderer=pydoc.plaintext)
    assert "Parameters" in fn.__doc__ and "Returns" in fn.__doc__
    for p in params:
        assert f"\n{p} :" in fn.__doc__, p
        assert p in text, p


def test_evaluate_progress_events_carry_elapsed_time(ftw):
    events = []
    est = ftw.evaluate(EXAMPLES / "t1.toml", grid=0.05, map=False, progress=events.append)
    assert events, "at least the final event"
    for e in events:
        assert e["phase"] == "evaluate" and 0 <= e["done"] <= e["total"]
    last = events[-1]
    assert last["done"] == last["total"] == est.task_points
    elapsed = [e["elapsed"] for e in events]
    assert elapsed == sorted(elapsed) and elapsed[0] >= 0
    assert elapsed[-1] >= est.seconds * 0.5


def test_design_progress_events_carry_elapsed_time(ftw):
    events = []
    d = ftw.design(JOB, progress=events.append)
    elapsed = [e["elapsed"] for e in events]
    assert len(elapsed) == len(events) and elapsed == sorted(elapsed)
    assert 0 <= elapsed[0] and elapsed[-1] <= d.seconds


def test_progress_true_shows_a_display(ftw, capsys):
    ftw.evaluate(EXAMPLES / "t1.toml", grid=0.1, map=False, progress=True)
    assert "ftw.evaluate" in capsys.readouterr().err
    with pytest.raises(TypeError, match="progress"):
        ftw.evaluate(EXAMPLES / "t1.toml", grid=0.1, progress=3)


def test_the_display_without_tqdm_is_one_line_with_the_elapsed_time(capsys):
    from ftw._progress import Display

    d = Display("ftw.design")
    d.tqdm = None
    d({"phase": "search", "generation": 3, "max_generations": 10, "run_best": 0.125, "elapsed": 1.25})
    d({"phase": "refining", "run_best": 0.5, "elapsed": 2.5})
    d.close()
    err = capsys.readouterr().err
    # Generations count from 1 (the event's `generation` is the third
    # finished); ratios as every front end writes them.
    assert err == "\rftw.design: 3/10 generations, 1.2 s best 12.5000%\rftw.design: refining, 2.5 s best 50.0000%\n", err


def test_design_out_refuses_another_jobs_result_unless_forced(ftw, tmp_path):
    other = tmp_path / "other.toml"
    text = JOB.read_text()
    assert "\nseed = " in text
    other.write_text(text.replace("\nseed = ", "\nseed = 1", 1))
    out = tmp_path / "run"
    cli("design", other, "--out", out, timeout=300)
    result = (out / "result.json").read_text()
    with pytest.raises(FileExistsError, match="holds another job's result.*force=True"):
        ftw.design(JOB, out=out)
    assert (out / "result.json").read_text() == result, "nothing overwritten"
    # The same job may run there again; force=True overwrites another's.
    ftw.design(JOB, out=tmp_path / "mine")
    ftw.design(JOB, out=tmp_path / "mine")
    d = ftw.design(JOB, out=out, force=True)
    assert (out / "result.json").read_text() == d.files["result.json"] != result
