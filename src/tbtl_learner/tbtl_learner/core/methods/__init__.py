"""Learning methods behind a registry, and the run loop apart from them (paper Secs. 3.3, 4.2, 4.3; ours).

    run = new_run("tensor", targets, sources, budget=1500, seed=2)   # a method by name, only what changes
    result = run.run(evaluator)

Each method is a module with a frozen config whose defaults are the method as the report names it:
``scratch``, ``direct`` (:mod:`.direct`), ``matrix``, ``tensor``, ``latent`` (Algorithm 1, :mod:`.algorithm1`;
they differ only in the initial basis), ``pg_ella`` (:mod:`.pg_ella`), ``mtl`` (constructive MTL of the sources,
:mod:`.mtl`) and ``shaped`` (ours, :mod:`.shaped`). The loop (:mod:`.loop`) charges the budget, keeps the
incumbents and checkpoints; a method only asks for rollouts and is told their outcomes (:mod:`.interface`).
"""

from __future__ import annotations

import dataclasses

from tbtl_learner.core.methods.algorithm1 import Algorithm1Config, Tensor
from tbtl_learner.core.methods.bases import Latent, LatentConfig, Matrix, MatrixConfig
from tbtl_learner.core.methods.direct import Direct, DirectConfig, Scratch, ScratchConfig
from tbtl_learner.core.methods.interface import Method, MethodConfig, Phase
from tbtl_learner.core.methods.loop import CHECKPOINT_VERSION, FAILED_COST, LearningRun, LearnResult, Progress, RunConfig
from tbtl_learner.core.methods.mtl import ConstructiveMtl, MtlConfig
from tbtl_learner.core.methods.pg_ella import PgElla, PgEllaConfig
from tbtl_learner.core.methods.shaped import Shaped
from tbtl_learner.core.methods.shaped_config import ShapedConfig

METHODS: dict[str, type[Method]] = {
    "scratch": Scratch, "direct": Direct, "matrix": Matrix, "tensor": Tensor, "latent": Latent,
    "pg_ella": PgElla, "mtl": ConstructiveMtl, "shaped": Shaped,
}
_BY_CONFIG = {method.Config: name for name, method in METHODS.items()}  # each method has a config class of its own
assert len(_BY_CONFIG) == len(METHODS), "two methods share a config class"
RUN_FIELDS = tuple(f.name for f in dataclasses.fields(RunConfig))

__all__ = [
    "CHECKPOINT_VERSION", "FAILED_COST", "METHODS", "Algorithm1Config", "DirectConfig", "LatentConfig", "LearnResult",
    "LearningRun", "MatrixConfig", "Method", "MethodConfig", "MtlConfig", "PgEllaConfig", "Phase", "Progress",
    "RunConfig", "ScratchConfig", "ShapedConfig", "configure", "method_class", "method_config", "method_name",
    "needs_sources", "new_run", "picks_first", "start_run",
]


def _method(name: str) -> type[Method]:
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; expected one of {', '.join(METHODS)}")
    return METHODS[name]


def method_config(name: str, **changes) -> MethodConfig:
    """The named method's config: its defaults (the method as reported) with ``changes``; an unknown option is
    named with the method's options. A retired option (``Config.RETIRED``) at the value the code runs as is
    dropped; at another value it is refused, naming the commit that removed it."""
    config_class = _method(name).Config
    for option in sorted(set(changes) & set(config_class.RETIRED)):
        value, commit = config_class.RETIRED[option]
        if changes[option] != value:
            raise ValueError(f"{name}'s option {option} was removed in commit {commit}, which kept it at {value!r}; "
                             f"{option} = {changes[option]!r} needs the code before that commit")
        changes = {k: v for k, v in changes.items() if k != option}
    fields = {f.name for f in dataclasses.fields(config_class)}
    unknown = sorted(set(changes) - fields)
    if unknown:
        raise ValueError(f"{name} has no option {', '.join(unknown)}; its options: {', '.join(sorted(fields))}")
    return config_class(**changes)


def method_name(config: MethodConfig) -> str:
    """The method a config is the options of."""
    if type(config) not in _BY_CONFIG:
        raise ValueError(f"{type(config).__name__} is no registered method's config")
    return _BY_CONFIG[type(config)]


def method_class(config: MethodConfig) -> type[Method]:
    return METHODS[method_name(config)]


def configure(name: str, **changes) -> tuple[MethodConfig, RunConfig]:
    """``changes`` split between the method's config and the run's (budget, seed, policy, weight_decay, keep_in)."""
    run = {k: v for k, v in changes.items() if k in RUN_FIELDS}
    method = {k: v for k, v in changes.items() if k not in RUN_FIELDS}
    return method_config(name, **method), RunConfig(**run)


def new_run(name: str, targets, sources=None, start_weights=None, **changes) -> LearningRun:
    """A run of the named method on ``targets``, with only what differs from its defaults and the run's."""
    return start_run(*configure(name, **changes), targets, sources, start_weights)


def start_run(method: MethodConfig, run: RunConfig, targets, sources=None, start_weights=None) -> LearningRun:
    """A run of the method whose config ``method`` is."""
    return LearningRun(targets, method_class(method), method, run, sources, start_weights)


def needs_sources(name: str) -> bool:
    return _method(name).needs_sources


def picks_first(name: str) -> bool:
    """The named method's first generation (at its defaults) is the pick of each target's best source."""
    return name in METHODS and getattr(method_config(name), "s_init", None) == "best"
