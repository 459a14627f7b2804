#!/usr/bin/env bash
# Reproduce the paper's experiments (set-up included): the 16-pair transfer matrix with every method
# and competitor, the keep-in study, the curriculum, the budget sweep, then results/study/REPORT.md and the pictures.
#   bash scripts/reproduce.sh            # full scale (several hours on 2 cores; resumes from its journals)
#   bash scripts/reproduce.sh --quick    # minutes; writes out/study-quick
# Other arguments go to `python -m tbtl_learner.study all` (see its --help).
set -eo pipefail
. "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/setup.sh"
cd "$TBTL_ROOT"
python -m tbtl_learner.study all "$@"
