#!/usr/bin/env bash
# Whole test suite: set up on first use (venv, pinned dependencies, colcon build), then pytest.
# Extra arguments go to pytest. Exits non-zero when any test fails or when none is collected.
set -eo pipefail
. "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/setup.sh"
cd "$TBTL_ROOT"
python -m pytest "$@"
