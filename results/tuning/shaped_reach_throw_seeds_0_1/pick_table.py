"""The table of pick_table.txt from picks.json (written by pick_analysis.py): one line per pair."""

import json
from collections import defaultdict

import numpy as np

rows = json.load(open("results/tuning/shaped_reach_throw_seeds_0_1/picks.json"))
by_pair = defaultdict(list)
for r in rows:
    by_pair[(r["source"], r["target"])].append(r)
print("source->target: final success | picked source's task cost per target | sources succeeding unchanged "
      "per target | picked starts that succeed | targets given to the default | picked source per target | "
      "final success per target")
for (source, target), units in sorted(by_pair.items(), key=lambda kv: (kv[0][1], kv[0][0])):
    final = [u["final"] for u in units]
    picked_task = np.round([u["task"][u["pick"]] for u in units], 1).tolist()
    succeeding = [sum(u["success"][:-1]) for u in units]  # the last candidate is the default policy
    picked_ok = sum(u["success"][u["pick"]] for u in units)
    from_default = sum(u["from_default"] for u in units)
    print(f"{source}->{target}: {np.mean(final):.0%} | {picked_task} | nsucc {succeeding} | picked ok {picked_ok} "
          f"| default {from_default} | picks {[u['pick'] for u in units]} | final {final}")
