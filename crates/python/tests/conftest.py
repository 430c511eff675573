"""Shared helpers of the Python package's tests.

The tests compare the extension (``import ftw``) with the ``ftw`` command line
(the reference: what the CLI computes and prints is the contract). The binary
comes from ``FTW_BIN``, else ``<repo>/target/release/ftw``; a test that needs
it fails (never skips) when it is missing, since CI always builds it.

Every subprocess is bounded by a timeout.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parents[2]
EXAMPLES = REPO / "examples"
PYTHON = sys.executable


def ftw_bin_path() -> Path:
    """The ``ftw`` binary the tests compare with (``FTW_BIN`` or target/release/ftw)."""
    return Path(os.environ.get("FTW_BIN") or REPO / "target" / "release" / "ftw")


def require_bin() -> Path:
    """The binary, or a test failure that says how to get it."""
    path = ftw_bin_path()
    if not (path.is_file() and os.access(path, os.X_OK)):
        pytest.fail(
            f"the ftw CLI binary is missing: {path} (build it with "
            "`cargo build --release -p ftw` or point FTW_BIN at it)",
            pytrace=False,
        )
    return path


@pytest.fixture(scope="session")
def ftw_bin() -> Path:
    return require_bin()


@pytest.fixture(scope="session")
def ftw():
    """The extension module; a failing import fails the test (never skips)."""
    try:
        import ftw as module
    except ImportError as e:  # pragma: no cover - a broken install
        pytest.fail(f"`import ftw` failed: {e}", pytrace=False)
    return module


def cli(*args: str | os.PathLike, timeout: float = 300, check: bool = True, env=None, cwd=None):
    """Runs ``ftw ARGS``; returns the CompletedProcess (text)."""
    cmd = [str(require_bin()), *map(str, args)]
    full_env = dict(os.environ)
    full_env.setdefault("RUST_LOG", "warn")
    if env:
        full_env.update(env)
    try:
        p = subprocess.run(
            cmd,
            capture_output=True,
            text=True,
            timeout=timeout,
            env=full_env,
            cwd=cwd,
            stdin=subprocess.DEVNULL,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"`{' '.join(cmd)}` did not finish within {timeout} s", pytrace=False)
    if check and p.returncode != 0:
        pytest.fail(
            f"`{' '.join(cmd)}` exited {p.returncode}:\n{p.stderr.strip()}", pytrace=False
        )
    return p


def cli_json(*args, timeout: float = 300) -> dict:
    """``ftw ARGS --json``, parsed."""
    p = cli(*args, "--json", timeout=timeout)
    return json.loads(p.stdout)


def cli_error(*args, timeout: float = 120) -> str:
    """The message of the one ``error: ...`` line a failing ``ftw ARGS`` prints."""
    p = cli(*args, timeout=timeout, check=False)
    assert p.returncode == 2, f"expected exit status 2, got {p.returncode}: {p.stderr}"
    lines = [line for line in p.stderr.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1, f"expected one `error:` line on stderr, got {p.stderr!r}"
    return lines[0][len("error: ") :]


def read_toml(path: Path) -> dict:
    with open(path, "rb") as f:
        return tomllib.load(f)


def wait_until(predicate, timeout: float, interval: float = 0.2, what: str = "condition"):
    """Polls ``predicate`` until it is true; fails after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}", pytrace=False)
        time.sleep(interval)


def stop_process(proc: subprocess.Popen, grace: float = 10.0) -> None:
    """SIGTERM, then SIGKILL after ``grace`` seconds; always reaps."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
