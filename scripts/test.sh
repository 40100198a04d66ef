#!/usr/bin/env bash
# Every test, Rust and Python (README, "Run the tests"): the Rust suite, then the Python
# package built with maturin into a venv under target/ and its pytest suite (python/tests).
# Needs, besides Rust and the system packages of the README, python3 with its venv module
# (Debian: python3-venv); the venv is made once and reused, the pinned test requirements
# (python/requirements-test.txt) come from PyPI.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release
venv=target/py-venv
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
# shellcheck disable=SC1091
. "$venv/bin/activate"
python -m pip install --quiet --disable-pip-version-check -r python/requirements-test.txt
# The extension into the venv (an editable install of python/penumbra), built with the
# release profile in the shared target/.
(cd python && maturin develop --release --quiet)
python -m pytest -q python/tests
