"""The lifelong latent-skill library, measured: leave one family out.

The library (:mod:`tbtl_learner.core.library`) of the study's sources (16 refined policies per
family) grows one family at a time, in FAMILIES order: versions 1-4, saved as ``<out>/library.npz``
with each version's ranks, fit and HOOI iterations (warm-started, and from HOSVD for comparison).
Leave one family out: for every target family F, the library of the other three families (grown
the same way) is the source of ``method`` (default Shaped, ours) on the transfer study's targets and
seeds at its budget; its runs go to ``<out>/library.json`` in the transfer study's row format
(source ``library``), so the report pairs them unit by unit with the same method's runs from each
single source family in ``transfer.json``. A journal (``library.runs.jsonl``) lets a stopped study
resume.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from tbtl_learner.core.artifacts import save_library
from tbtl_learner.core.evaluation import Evaluator
from tbtl_learner.core.library import SkillLibrary, add_tasks, empty_library
from tbtl_learner.core.methods import method_config
from tbtl_learner.core.sources import imitation_sources, refined_sources, source_fingerprint
from tbtl_learner.study.schema import METHODS, Scale, StudyProgress, learn, seed_targets
from tbtl_learner.study.transfer import run_row
from tbtl_sim.core.families import FAMILIES
from tbtl_sim.core.tasks import source_variants

LIBRARY_FILE = "library.json"
LIBRARY_SOURCE = "library"  # the source label of the leave-one-family-out runs


def grown_library(policies: dict[str, np.ndarray], scale: Scale, families, from_scratch: bool = False
                  ) -> SkillLibrary:
    """The library of ``families``' sources, one family added per version."""
    library = empty_library()
    for family in families:
        library = add_tasks(library, source_variants(family, scale.sources), policies[family], note=f"{family} sources",
                            from_scratch=from_scratch)
    return library


def library_study(scale: Scale, evaluator: Evaluator, out: Path, cache: str | Path, method: str = "shaped",
                  log=print) -> dict:
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    policies = {}
    for family in FAMILIES:
        imitation = imitation_sources(family, scale.sources, cache=cache, log=log)
        policies[family] = np.asarray(refined_sources(family, imitation, evaluator, scale.refine_budget, cache=cache,
                                                      log=log).source_weights)
    whole = grown_library(policies, scale, FAMILIES)
    save_library(whole, out / "library.npz")
    hosvd = grown_library(policies, scale, FAMILIES, from_scratch=True)
    growth = [{**warm, "hosvd_iterations": cold["hooi_iterations"], "hosvd_fit_error": cold["fit_error"]}
              for warm, cold in zip(whole.history, hosvd.history)]
    journal = out / "library.runs.jsonl"
    # The journal resumes only the same study: same scale, method and options, and sources of the same code.
    learner_method, _, changes = METHODS[method]
    options = dataclasses.asdict(method_config(learner_method, **changes))  # the method's whole config
    key = json.dumps({"scale": scale.__dict__, "method": method, "options": options,
                      "fingerprints": {f: source_fingerprint(f) for f in FAMILIES}}, sort_keys=True)
    done = {}
    if journal.exists():
        lines = journal.read_text().splitlines()
        if lines and lines[0] == key:
            for line in lines[1:]:
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue  # a line cut by a kill: that run is redone
                done[(row["target"], row["seed"])] = row
    if not done:
        journal.write_text(key + "\n")
    progress = StudyProgress(len(FAMILIES) * len(scale.seeds) * scale.budget, log)
    runs = []
    learner_method, policy, options = METHODS[method]
    for target in FAMILIES:
        others = [f for f in FAMILIES if f != target]
        sources = grown_library(policies, scale, others).latent_skills()
        for seed in scale.seeds:
            row = done.get((target, seed))
            if row is None:
                t0 = time.perf_counter()
                result = learn(seed_targets(target, scale.targets, seed), learner_method, scale.budget, seed, evaluator,
                               sources, policy=policy, **options)
                row = {**run_row(LIBRARY_SOURCE, target, method, seed, scale.targets, result, time.perf_counter() - t0),
                       "library_families": others}
                with journal.open("a") as f:
                    f.write(json.dumps(row) + "\n")
            runs.append(row)
            progress.add(scale.budget, f"library of {'+'.join(others)} -> {target} seed {seed}: success "
                                       f"{row['success_rate']:.0%}, cost/rollout {row['total_cost'] / row['rollouts']:.1f}")
    study = {"scale": scale.__dict__, "method": method, "growth": growth, "library_ranks": whole.ranks,
             "runs": runs, "wall_s": time.perf_counter() - started}
    (out / LIBRARY_FILE).write_text(json.dumps(study))
    return study
