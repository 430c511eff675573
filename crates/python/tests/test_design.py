"""ftw.design against ``ftw design``: the same files, byte for byte.

The job is examples/jobs/planar3-limits.toml (population 40, 10 generations,
grid 0.1: about a second on two cores); e2e.toml (60 generations, 13-60 s)
would make the file take a minute for no more coverage.
"""

from __future__ import annotations

import json

import pytest

from conftest import EXAMPLES, cli, read_toml

JOB = EXAMPLES / "jobs" / "planar3-limits.toml"
FILES = ["result.json", "best.toml", "best.urdf", "convergence.svg", "workspace.svg"]


@pytest.fixture(scope="module")
def cli_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli-design")
    cli("design", JOB, "--out", out, timeout=300)
    return out


@pytest.fixture(scope="module")
def run(ftw):
    events = []
    design = ftw.design(JOB, progress=events.append)
    return design, events


def test_files_equal_the_cli_byte_for_byte(ftw, run, cli_out):
    design, _ = run
    assert isinstance(design, ftw.Design)
    assert set(FILES) <= set(design.files)
    for name in FILES:
        want = (cli_out / name).read_bytes().decode()
        assert design.files[name] == want, f"{name} differs from ftw design's"


def test_result_fields(ftw, run, cli_out):
    design, _ = run
    result = json.loads((cli_out / "result.json").read_text())
    assert design.ratio == result["ratio"]
    assert design.result == result
    assert design.result == json.loads(design.files["result.json"])
    assert design.stop in ("max-generations", "stalled")
    assert isinstance(design.evaluations, int) and design.evaluations > 0
    assert design.seconds > 0 and design.threads >= 1
    assert len(design.history) == len(result["history"])
    for got, want in zip(design.history, result["history"]):
        # Counted from 1, as every display counts them; result.json's
        # history is indexed from 0.
        assert got["generation"] == want["generation"] + 1
        for key in ("best", "mean"):
            assert got[key] == want[key], key
    # `best` is best.toml as written, and evaluates to the ratio.
    assert isinstance(design.best, ftw.Robot)
    assert ftw.evaluate(design.best, map=False).ratio == design.ratio
    best_file = ftw.Robot.from_text(design.files["best.toml"])
    assert ftw.evaluate(best_file, map=False).ratio == design.ratio


def test_progress_once_per_generation(run):
    design, events = run
    search = [e for e in events if e["phase"] == "search"]
    refining = [e for e in events if e["phase"] == "refining"]
    assert len(search) == len(design.history)
    gens = [e["generation"] for e in search]
    assert gens == sorted(gens) and len(set(gens)) == len(gens), gens
    assert gens == [h["generation"] for h in design.history]
    # Counted from 1, as ftw design, ftw watch and the dashboard count them.
    assert gens == list(range(1, len(gens) + 1)), gens
    # The whole run's time left, as a range, from the first generation on.
    for e in search:
        lo, hi = e["eta_seconds"]
        assert 0 <= lo <= hi, e
    max_gen = read_toml(JOB)["ga"]["max_generations"]
    for e in search:
        assert e["max_generations"] == max_gen
        for key in ("best", "mean", "run_best", "evaluations"):
            assert key in e, key
        assert 0 <= e["mean"] <= e["best"] <= e["run_best"] + 1e-15
    evals = [e["evaluations"] for e in search]
    assert evals == sorted(evals) and evals[-1] > 0
    assert len(refining) == 1 and events[-1]["phase"] == "refining"
    # The search, then the re-ranking at the verification fidelity, then the refinement.
    phases = [e["phase"] for e in events]
    assert phases == ["search"] * len(search) + ["re-ranking", "refining"], phases
    assert events[-2]["candidates"] == 8
    for e, h in zip(search, design.history):
        assert e["best"] == h["best"] and e["mean"] == h["mean"]


def test_dict_job_and_threads_give_the_same_files(ftw, run):
    design, _ = run
    other = ftw.design(read_toml(JOB), threads=1)
    for name in FILES:
        assert other.files[name] == design.files[name], name
    assert other.threads == 1


def test_write_and_out(ftw, run, tmp_path):
    design, _ = run
    design.write(tmp_path / "a" / "b")
    for name in FILES:
        assert (tmp_path / "a" / "b" / name).read_text() == design.files[name]
    d2 = ftw.design(JOB, out=tmp_path / "out")
    for name in FILES:
        assert (tmp_path / "out" / name).read_text() == design.files[name]
    assert d2.files == design.files


def test_progress_runs_on_the_calling_thread(ftw):
    import threading

    threads = set()
    ftw.design(JOB, progress=lambda e: threads.add(threading.get_ident()))
    assert threads == {threading.get_ident()}


class Stop(Exception):
    pass


def test_raising_callback_stops_the_run(ftw):
    calls = []

    def progress(event):
        calls.append(event)
        if len(calls) == 3:
            raise Stop("enough")

    with pytest.raises(Stop, match="enough"):
        ftw.design(JOB, progress=progress)
    # Not called again after it raised (the job has 10 generations).
    assert len(calls) == 3, calls
    assert all(e["phase"] == "search" for e in calls)


def test_callback_error_is_not_swallowed_in_refining(ftw):
    def progress(event):
        if event["phase"] == "refining":
            raise KeyError("refining")

    with pytest.raises(KeyError):
        ftw.design(JOB, progress=progress)


def test_resume_continues_an_interrupted_run_to_the_same_files(ftw, run, tmp_path):
    design, _ = run
    out = tmp_path / "run"
    seen = []

    def progress(event):
        seen.append(event)
        if len(seen) == 4:
            raise Stop("interrupted")

    with pytest.raises(Stop):
        ftw.design(JOB, progress=progress, out=out)
    assert (out / "job.toml").read_text() == JOB.read_text()
    saved = json.loads((out / "state.json").read_text())
    assert 0 <= saved["generation"] < len(design.history) - 1
    resumed = ftw.design(resume=out)
    for name in FILES:
        assert resumed.files[name] == design.files[name], name
        assert (out / name).read_text() == design.files[name], name


def test_resume_needs_a_run_directory(ftw, tmp_path):
    with pytest.raises(OSError, match="no job.toml or job.json"):
        ftw.design(resume=tmp_path)
    with pytest.raises(TypeError, match="not both"):
        ftw.design(JOB, resume=tmp_path)
