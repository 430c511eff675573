"""ftw.Client against a real farm: ``ftw coordinator`` and one ``ftw worker`` on
127.0.0.1, with tokens (FTW_TOKEN for clients, FTW_WORKER_TOKEN for the worker),
in a temporary data dir."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import threading
import time

import pytest

from conftest import EXAMPLES, cli, read_toml, require_bin, stop_process, wait_until

TOKEN = "secret-secret-secret"
JOB = EXAMPLES / "jobs" / "planar3-limits.toml"
LONG_JOB = EXAMPLES / "jobs" / "case1-planar3.toml"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def farm(tmp_path_factory):
    """(url, data dir): a coordinator and a worker of capacity 2, stopped at the end."""
    binary = str(require_bin())
    data = tmp_path_factory.mktemp("farm-data")
    logs = tmp_path_factory.mktemp("farm-logs")
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    env = {**os.environ, "FTW_TOKEN": TOKEN, "FTW_WORKER_TOKEN": TOKEN + "-worker", "RUST_LOG": "info"}
    env.pop("FTW_COORDINATOR", None)
    procs, handles = [], []
    try:
        coord_log = open(logs / "coordinator.log", "w")
        handles.append(coord_log)
        procs.append(
            subprocess.Popen(
                [binary, "coordinator", "--listen", f"127.0.0.1:{port}", "--data", str(data)],
                env=env,
                stdout=coord_log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
            )
        )

        def healthy():
            if procs[0].poll() is not None:
                pytest.fail(
                    f"the coordinator exited {procs[0].returncode}:\n"
                    + (logs / "coordinator.log").read_text(),
                    pytrace=False,
                )
            return cli("health", "--coordinator", url, check=False, timeout=15).returncode == 0

        wait_until(healthy, timeout=30, interval=0.3, what=f"`ftw health --coordinator {url}`")
        worker_log = open(logs / "worker.log", "w")
        handles.append(worker_log)
        procs.append(
            subprocess.Popen(
                [binary, "worker", "--coordinator", url, "--capacity", "2", "--name", "pytest"],
                env=env,
                stdout=worker_log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
            )
        )
        yield url, data
    finally:
        # The worker first (it drains), then the coordinator; each bounded.
        for p in reversed(procs):
            stop_process(p, grace=10)
        for h in handles:
            h.close()


@pytest.fixture()
def client(ftw, farm, monkeypatch):
    monkeypatch.delenv("FTW_TOKEN", raising=False)
    monkeypatch.delenv("FTW_COORDINATOR", raising=False)
    url, _ = farm
    return ftw.Client(url, token=TOKEN, timeout=30)


@pytest.fixture(scope="module")
def embedded(ftw):
    """What ftw.design writes for JOB, as bytes."""
    return {k: v.encode() for k, v in ftw.design(JOB).files.items()}


def bounded(fn, timeout: float, what: str):
    """fn() on a daemon thread; fails the test when it has not returned within timeout."""
    box = {}

    def target():
        try:
            box["value"] = fn()
        except BaseException as e:  # re-raised on the test's thread
            box["error"] = e

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(timeout)
    if t.is_alive():
        pytest.fail(f"{what} did not return within {timeout} s", pytrace=False)
    if "error" in box:
        raise box["error"]
    return box["value"]


def watch_all(client, job_id, timeout=180):
    """Every event of watch(id) up to the finished one, bounded in time."""

    def collect():
        events = []
        for event in client.watch(job_id):
            events.append(event)
            if event["type"] == "finished":
                break
        return events

    return bounded(collect, timeout, f"watch({job_id!r})")


def check_finished_events(events, max_generations):
    assert events, "no events"
    assert events[-1]["type"] == "finished"
    assert events[-1]["job"]["state"] == "succeeded", events[-1]
    gens = [e for e in events if e["type"] == "generation"]
    assert gens, "no generation events"
    numbers = [e["generation"] for e in gens]
    assert numbers == sorted(numbers) and len(set(numbers)) == len(numbers), numbers
    # Counted from 1, as the embedded design's events.
    assert 1 <= numbers[0] and numbers[-1] <= max_generations, numbers
    for e in gens:
        assert e["max_generations"] == max_generations
        for key in ("best", "mean", "run_best"):
            assert isinstance(e[key], float), key
    assert {e["type"] for e in events} <= {"generation", "phase", "refining", "finished"}


def test_health(client):
    assert client.health() is True


def test_url_and_env_defaults(ftw, farm, monkeypatch):
    url, _ = farm
    monkeypatch.setenv("FTW_COORDINATOR", url)
    monkeypatch.setenv("FTW_TOKEN", TOKEN)
    c = ftw.Client()
    assert c.url == url
    assert isinstance(c.jobs(), list)


def test_submit_path_watch_result(ftw, client, embedded, tmp_path):
    job_id = client.submit(JOB)
    assert isinstance(job_id, str) and job_id
    events = watch_all(client, job_id)
    check_finished_events(events, read_toml(JOB)["ga"]["max_generations"])
    files = client.result(job_id, out=tmp_path / "res")
    assert set(files) >= {"result.json", "best.toml", "best.urdf", "convergence.svg"}
    assert all(isinstance(v, bytes) for v in files.values())
    # The farm is byte-identical to the embedded designer.
    assert files["result.json"] == embedded["result.json"]
    assert files["best.toml"] == embedded["best.toml"]
    for name, content in files.items():
        assert (tmp_path / "res" / name).read_bytes() == content
    info = client.job(job_id)
    for key in (
        "id",
        "name",
        "state",
        "seed",
        "generations_done",
        "max_generations",
        "best_fitness",
        "error",
        "created_unix",
        "updated_unix",
        "evaluations",
        "ratio",
        "verification",
    ):
        assert key in info, key
    # One headline: the job's ratio is result.json's.
    assert info["ratio"] == json.loads(files["result.json"])["ratio"]
    assert info["verification"] == "grid 0.025"
    assert info["id"] == job_id and info["state"] == "succeeded"
    assert info["name"] == "planar3-limits" and info["seed"] == 1
    assert info["generations_done"] == len(json.loads(files["result.json"])["history"])
    assert events[-1]["job"]["id"] == job_id
    assert job_id in [j["id"] for j in client.jobs()]


def test_submit_dict(client, embedded):
    job_id = client.submit(read_toml(JOB))
    events = watch_all(client, job_id)
    check_finished_events(events, read_toml(JOB)["ga"]["max_generations"])
    assert client.result(job_id)["result.json"] == embedded["result.json"]
    ids = [j["id"] for j in client.jobs()]
    assert job_id in ids


def test_watch_is_an_iterator(ftw, client):
    job_id = client.submit(JOB)
    w = client.watch(job_id)
    assert isinstance(w, ftw.Watch)
    assert iter(w) is w
    first = bounded(lambda: next(w), 60, "next(watch)")
    assert first["type"] in ("generation", "phase", "refining", "finished")
    watch_all(client, job_id)


WATCH_CHILD = """
import sys, ftw
c = ftw.Client(sys.argv[1], token=sys.argv[2])
for event in c.watch(sys.argv[3]):
    print("event", event["type"], flush=True)
print("finished", flush=True)
"""


def test_sigint_stops_watch_within_a_second(ftw, client, farm):
    """Ctrl-C in a blocking Client.watch: KeyboardInterrupt within a second."""
    import queue
    import signal
    import sys

    url, _ = farm
    job_id = client.submit(LONG_JOB)
    proc = subprocess.Popen(
        [sys.executable, "-c", WATCH_CHILD, url, TOKEN, job_id],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
    )
    lines: queue.Queue = queue.Queue()

    def read():
        for line in iter(proc.stdout.readline, ""):
            lines.put(line)
        lines.put(None)

    threading.Thread(target=read, daemon=True).start()
    try:
        line = lines.get(timeout=120)
        assert line is not None and line.startswith("event"), (line, proc.stderr.read() if line is None else "")
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pytest.fail("the watching child was still running 10 s after SIGINT", pytrace=False)
        elapsed = time.monotonic() - sent
        stderr = proc.stderr.read()
        assert proc.returncode != 0
        assert "KeyboardInterrupt" in stderr, stderr
        assert elapsed <= 1.0, f"exited {elapsed:.2f} s after SIGINT (at most 1.0 s)"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        assert client.cancel(job_id)["state"] == "cancelled"


def test_cancel(client):
    job_id = client.submit(LONG_JOB)
    answer = client.cancel(job_id)
    assert answer["id"] == job_id
    assert answer["state"] == "cancelled"
    assert client.job(job_id)["state"] == "cancelled"
    events = watch_all(client, job_id, timeout=30)
    assert events[-1]["type"] == "finished" and events[-1]["job"]["state"] == "cancelled"


def test_not_found(ftw, client):
    with pytest.raises(ftw.FarmError) as e:
        client.job("nope")
    assert e.value.code == "NOT_FOUND"
    assert isinstance(e.value.message, str) and e.value.message
    with pytest.raises(ftw.FarmError) as e:
        client.result("nope")
    assert e.value.code == "NOT_FOUND"


def test_bad_job_is_invalid_argument(ftw, client):
    bad = read_toml(JOB)
    bad["ga"]["population"] = 0
    with pytest.raises(ftw.FarmError) as e:
        client.submit(bad)
    assert e.value.code == "INVALID_ARGUMENT"
    assert "ga.population" in e.value.message
    assert e.value.field == "ga.population"


def test_wrong_or_missing_token_is_unauthenticated(ftw, farm, monkeypatch):
    monkeypatch.delenv("FTW_TOKEN", raising=False)
    url, _ = farm
    for c in (ftw.Client(url, token="wrong"), ftw.Client(url)):
        with pytest.raises(ftw.FarmError) as e:
            c.jobs()
        assert e.value.code == "UNAUTHENTICATED"
        with pytest.raises(ftw.FarmError) as e:
            c.submit(JOB)
        assert e.value.code == "UNAUTHENTICATED"
    # The health service stays open for probes.
    assert ftw.Client(url, token="wrong").health() is True


def test_nobody_listening_is_unavailable(ftw, monkeypatch):
    monkeypatch.delenv("FTW_TOKEN", raising=False)
    c = ftw.Client(f"http://127.0.0.1:{free_port()}", timeout=5)
    start = time.monotonic()
    with pytest.raises(ftw.FarmError) as e:
        c.jobs()
    assert e.value.code == "UNAVAILABLE"
    assert time.monotonic() - start < 30


def test_farm_error_is_a_runtime_error(ftw):
    assert issubclass(ftw.FarmError, RuntimeError)
