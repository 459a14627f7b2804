import json
from collections import defaultdict
import numpy as np
rows = json.load(open("results/tuning/shaped_reach_throw_seeds_0_1/picks.json"))
by = defaultdict(list)
for r in rows:
    by[(r["source"], r["target"])].append(r)
print("pair: final success | pick task cost (picked) | best task cost of any source | #sources succeeding | picked succeeded | from_default | distinct picks")
for (s, t), rs in sorted(by.items(), key=lambda kv: (kv[0][1], kv[0][0])):
    fin = np.mean([r["final"] for r in rs])
    picked_task = [r["task"][r["pick"]] for r in rs]
    best_task = [min(r["task"][:-1]) for r in rs]
    nsucc = [sum(r["success"][:-1]) for r in rs]
    psucc = [r["success"][r["pick"]] for r in rs]
    fd = sum(r["from_default"] for r in rs)
    picks = [r["pick"] for r in rs]
    print(f"{s}->{t}: {fin:.0%} | {np.round(picked_task,1).tolist()} | nsucc {nsucc} | picked ok {sum(psucc)} | default {fd} | picks {picks} | final {[r['final'] for r in rs]}")
