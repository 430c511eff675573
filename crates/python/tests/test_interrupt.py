"""Ctrl-C and the GIL: SIGINT stops a running ftw.design within a second with
KeyboardInterrupt, and other Python threads run while the estimator does."""

from __future__ import annotations

import queue
import signal
import subprocess
import threading
import time

import pytest

from conftest import EXAMPLES, PYTHON, REPO

# case1-planar3: population 600 at grid 0.005, 300 generations (about 70 s on two
# cores): far from done when the signal comes.
LONG_JOB = EXAMPLES / "jobs" / "case1-planar3.toml"

CHILD = """
import sys, ftw
def progress(event):
    print("progress", event.get("phase"), event.get("generation"), flush=True)
ftw.design(sys.argv[1], progress=progress)
print("finished", flush=True)
"""


def reader(stream, lines: queue.Queue):
    for line in iter(stream.readline, ""):
        lines.put(line)
    lines.put(None)


def start_child(code: str, *args: str) -> tuple[subprocess.Popen, queue.Queue]:
    proc = subprocess.Popen(
        [PYTHON, "-c", code, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
        cwd=REPO,
    )
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=reader, args=(proc.stdout, lines), daemon=True).start()
    return proc, lines


def wait_for_line(proc, lines: queue.Queue, prefix: str, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            pytest.fail(f"no `{prefix}` line from the child within {timeout} s", pytrace=False)
        try:
            line = lines.get(timeout=left)
        except queue.Empty:
            continue
        if line is None:
            proc.wait(timeout=10)
            pytest.fail(
                f"the child exited ({proc.returncode}) before printing `{prefix}`:\n"
                f"{proc.stderr.read()}",
                pytrace=False,
            )
        if line.startswith(prefix):
            return line


def test_sigint_stops_design_within_a_second(ftw):
    proc, lines = start_child(CHILD, str(LONG_JOB))
    try:
        wait_for_line(proc, lines, "progress search", timeout=120)
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pytest.fail("the child was still running 10 s after SIGINT", pytrace=False)
        elapsed = time.monotonic() - sent
        stderr = proc.stderr.read()
        assert proc.returncode != 0, "the design should not have finished"
        assert "KeyboardInterrupt" in stderr, stderr
        assert elapsed <= 1.0, f"exited {elapsed:.2f} s after SIGINT (at most 1.0 s)"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def test_sigint_stops_evaluate_within_a_second(ftw):
    # S5 at grid 0.01 on one thread: minutes of work.
    code = """
import sys, time, ftw
robot = ftw.Robot(sys.argv[1])
print("start", flush=True)
ftw.evaluate(robot, grid=0.01, threads=1, map=False)
print("finished", flush=True)
"""
    proc, lines = start_child(code, str(EXAMPLES / "spatial5.toml"))
    try:
        wait_for_line(proc, lines, "start", timeout=60)
        time.sleep(1.0)  # well inside the estimator
        assert proc.poll() is None, "the evaluation ended too soon to interrupt"
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pytest.fail("the child was still running 10 s after SIGINT", pytrace=False)
        elapsed = time.monotonic() - sent
        stderr = proc.stderr.read()
        assert proc.returncode != 0
        assert "KeyboardInterrupt" in stderr, stderr
        assert elapsed <= 1.0, f"exited {elapsed:.2f} s after SIGINT (at most 1.0 s)"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def test_keyboard_interrupt_can_be_caught_and_the_module_used_again(ftw):
    code = """
import sys, ftw
def progress(event):
    print("progress", event.get("phase"), event.get("generation"), flush=True)
try:
    ftw.design(sys.argv[1], progress=progress)
except KeyboardInterrupt:
    print("caught", flush=True)
est = ftw.evaluate(sys.argv[2])
print("again", est.s_f, flush=True)
"""
    proc, lines = start_child(code, str(LONG_JOB), str(EXAMPLES / "p3b.toml"))
    try:
        wait_for_line(proc, lines, "progress search", timeout=120)
        proc.send_signal(signal.SIGINT)
        wait_for_line(proc, lines, "caught", timeout=5)
        wait_for_line(proc, lines, "again", timeout=60)
        proc.wait(timeout=10)
        assert proc.returncode == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def test_evaluate_releases_the_gil(ftw):
    """A Python thread keeps ticking while ftw.evaluate runs on one thread."""
    robot = ftw.Robot(EXAMPLES / "spatial5.toml")  # grid 0.08 on one thread: about 0.8 s
    ticks: list[float] = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.005)

    t = threading.Thread(target=ticker, daemon=True)
    t.start()
    try:
        time.sleep(0.05)
        start = time.monotonic()
        ftw.evaluate(robot, threads=1, grid=0.08, map=False)
        end = time.monotonic()
    finally:
        stop.set()
        t.join(timeout=5)
    assert end - start > 0.2, "the evaluation is too short to tell"
    inside = [x for x in ticks if start <= x <= end]
    times = [start, *inside, end]
    gap = max(b - a for a, b in zip(times, times[1:]))
    # Holding the GIL would leave one gap as long as the evaluation.
    assert gap < 0.25, f"the ticker stalled {gap:.3f} s during a {end - start:.2f} s evaluate"
    assert len(inside) > 10
