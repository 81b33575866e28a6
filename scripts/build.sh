#!/usr/bin/env bash
# Rebuild the C extension adp._core into the existing .venv (serialised with a lock so that
# several shells can call it at once).  The full setup is scripts/dev.sh.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
# The build leaves an adp.egg-info at the root; when Python runs from the root it would shadow
# the installed metadata (and its entry points), so it is removed.
flock /tmp/adp-build.lock sh -c '.venv/bin/python -m pip install -q --no-deps --no-build-isolation -e . && rm -rf adp.egg-info'
