#!/usr/bin/env bash
# Main job: set up on first use, bring up sim, policy and learner nodes, learn ball-in-cup by tensor
# transfer from throwing sources, drive the learned policies over ROS, record the best rollout as a
# bag and write the pictures (out/demo). Extra arguments go to tbtl_learner.demo (see --help:
# --budget, --targets, --seed, --evaluator pool|inprocess|ros, --source, --family, --method, --out).
set -eo pipefail
. "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/setup.sh"
cd "$TBTL_ROOT"
python -m tbtl_learner.demo "$@"
