#!/usr/bin/env bash
# Main job: set up on first use, then demonstrate, imitate and roll out each skill family,
# writing one picture per family and out/demo/imitation.json. Extra arguments go to
# tbtl_learner.foundation_demo (--out DIR, --families ..., --variants N).
set -eo pipefail
. "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/setup.sh"
cd "$TBTL_ROOT"
python -m tbtl_learner.foundation_demo "$@"
