"""The evaluator on Ray: rollout jobs spread over Ray actors, each owning a pybullet world.

For users who outgrow one machine: ``RayEvaluator()`` starts a local Ray (one actor per core);
``RayEvaluator(address="ray://head:10001")`` (or ``"auto"`` on a cluster node) joins a running
cluster, where the actors land on its nodes. The nodes need this package importable (the same
checkout on each, or a Ray runtime environment). Results equal the in-process evaluator's: the
same rollout code, deterministic episodes (tested). Kept in its own module so that nothing else
imports ray.
"""

from __future__ import annotations

from collections.abc import Sequence

from tbtl_learner.core.evaluation import DEFAULT_ENGINE, WORKER_THREAD_LIMITS, InProcessEvaluator, RolloutJob
from tbtl_sim.core.episode import EpisodeResult
from tbtl_sim.core.physics import PhysicsConfig
from tbtl_sim.core.tasks import EPISODE_DURATION


class _RolloutActor:
    """One in-process evaluator (a pybullet world) in a Ray worker process."""

    def __init__(self, config: PhysicsConfig | None, duration: float, engine: str) -> None:
        self.evaluator = InProcessEvaluator(config, duration, engine)

    def run(self, jobs: list[RolloutJob]) -> list[EpisodeResult]:
        return self.evaluator.evaluate(jobs)


class RayEvaluator:
    """``workers`` actors (default: the cluster's CPUs); a batch is cut into contiguous chunks, one per
    actor call, so each actor keeps the scenes of its chunk cached."""

    def __init__(self, workers: int | None = None, address: str | None = None, config: PhysicsConfig | None = None,
                 duration: float = EPISODE_DURATION, chunks_per_worker: int = 4, engine: str = DEFAULT_ENGINE) -> None:
        import ray

        self._ray = ray
        self._started_ray = not ray.is_initialized()
        if self._started_ray:
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
        self.workers = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        # The thread limits reach the worker's environment before it imports numpy (Ray sets
        # runtime_env env_vars when it starts the worker process).
        actor = ray.remote(num_cpus=1, runtime_env={"env_vars": dict(WORKER_THREAD_LIMITS)})(_RolloutActor)
        self.actors = [actor.remote(config, duration, engine) for _ in range(self.workers)]
        self.engine = engine
        self.chunks_per_worker = chunks_per_worker

    @property
    def description(self) -> str:
        return f"Ray ({self.workers} actors, {self.engine} engine)"

    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        jobs = list(jobs)
        if not jobs:
            return []
        size = max(1, -(-len(jobs) // (self.workers * self.chunks_per_worker)))
        chunks = [jobs[i:i + size] for i in range(0, len(jobs), size)]
        futures = [self.actors[k % self.workers].run.remote(chunk) for k, chunk in enumerate(chunks)]
        return [result for chunk in self._ray.get(futures) for result in chunk]

    def interrupt(self) -> None:
        """Nothing: the batch runs to its end on the actors (a generation lasts seconds)."""

    def close(self) -> None:
        for actor in self.actors:
            self._ray.kill(actor)
        self.actors = []
        if self._started_ray:
            self._ray.shutdown()
