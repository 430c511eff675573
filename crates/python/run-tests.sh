#!/usr/bin/env bash
# The Python package's tests (README "Python package"), as CI runs them:
#   crates/python/run-tests.sh [PYTEST ARGS...]
# Makes a virtual environment (target/py-venv, or $FTW_PY_VENV), builds a wheel
# of this checkout into target/wheels (maturin, through pip), installs the
# package the way the README says (`pip install .`, with the test extras),
# builds the release `ftw` binary the tests compare against, and runs pytest on
# crates/python/tests. About 4 min of build on 2 cores when target/ is cold
# (the wheel and `pip install .` share target/), then about 40 s of tests.
set -euo pipefail
cd "$(dirname "$0")/../.."

venv=${FTW_PY_VENV:-target/py-venv}
python=${PYTHON:-python3}
[ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --upgrade pip

echo "== python: wheel (pip wheel . -> target/wheels)"
rm -rf target/wheels
"$venv/bin/python" -m pip wheel --quiet --disable-pip-version-check --no-deps -w target/wheels .
ls -l target/wheels

echo "== python: pip install '.[test]'"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps .
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check ".[test]"

echo "== python: release ftw binary for the comparisons"
cargo build --release --locked -p ftw

echo "== python: pytest crates/python/tests"
FTW_BIN="$PWD/target/release/ftw" "$venv/bin/python" -m pytest crates/python/tests -q "$@"
