#!/usr/bin/env bash
# Reproduce the paper's experiments (set-up included): the 16-pair transfer matrix with every method
# and competitor, the curriculum, then results/study/REPORT.md and the pictures.
#   bash scripts/reproduce.sh            # full scale (about an hour on 2 cores)
#   bash scripts/reproduce.sh --quick    # minutes; writes out/study-quick
# Other arguments go to `python -m tbtl_learner.study all` (see its --help).
set -eo pipefail
. "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/setup.sh"
cd "$TBTL_ROOT"
python -m tbtl_learner.study all "$@"
