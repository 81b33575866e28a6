#!/usr/bin/env bash
# Rebuild the C extension adp._core into the existing .venv (serialised with a lock so that
# several shells can call it at once).  The full setup is scripts/dev.sh.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
exec flock /tmp/adp-build.lock .venv/bin/python -m pip install -q --no-deps --no-build-isolation -e .
