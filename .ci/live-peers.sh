#!/usr/bin/env bash
# The live path's tests against real peers (dv-processing's NetworkWriter and
# NetworkReader, faery's UDP encoder, pymavlink), all on 127.0.0.1, with the
# peers from PyPI in a virtual environment. BLURNAV_REQUIRE_PEERS=1 turns a
# peer test's skip into a failure, so CI cannot pass by skipping. Needs
# python3 (>= 3.9) with venv and access to PyPI; run from anywhere.
#
# The venv is CI's one venv, BLURNAV_CI_VENV (default target/ci-venv, as
# .ci/python names it): reused when it exists (run this after .ci/python,
# which makes it afresh with faery and dv-processing at these pins, and only
# pymavlink is added), made here otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${BLURNAV_CI_VENV:-target/ci-venv}"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
# Wheels only: all three ship manylinux wheels, so nothing builds here.
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --only-binary=:all: \
    "dv-processing==2.1.1" "faery==0.7.1" "pymavlink==2.4.50"
export BLURNAV_PEER_PYTHON
BLURNAV_PEER_PYTHON="$(cd "$VENV" && pwd)/bin/python"
export BLURNAV_REQUIRE_PEERS=1
cargo test --release -p blurnav-live --test peers --test faults
cargo test --release -p blurnav-cli --test live
