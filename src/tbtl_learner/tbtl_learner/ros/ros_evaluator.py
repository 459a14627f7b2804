"""The evaluator over ROS: rollout jobs run as lockstep episodes on sim_node + policy_node pairs.

One pair (namespace ``/tbtl``) by default; given several namespaces (``/w0``, ``/w1``, ... each a
sim+policy pair, on this machine or any other on the DDS domain; ``scripts/ros_workers.sh``
starts N of them) the jobs of a batch are spread over the pairs: one thread per pair takes the
next job as soon as its pair is free. Each pair is deterministic, so which pair ran a job does not
change its result (tested against the in-process evaluator).

:meth:`RosEvaluator.interrupt` (the learner node stopping) ends every wait for a pair at once and
makes ``evaluate`` raise :class:`EvaluationInterrupted` rather than return failed rollouts, so a
learner never checkpoints a generation whose rollouts were cut.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Sequence

from rclpy.context import Context

from tbtl_learner.core.evaluation import RolloutJob
from tbtl_learner.ros.commander import EpisodeCommander, EpisodeError
from tbtl_sim.core.episode import EpisodeResult
from tbtl_sim.core.physics import PhysicsConfig
from tbtl_sim.core.tasks import EPISODE_DURATION


class EvaluationInterrupted(EpisodeError):
    """The evaluator was interrupted: the batch's results are incomplete and must not be used."""


class RosEvaluator:
    """Runs jobs over ROS on the sim+policy pairs under ``namespace`` (a name or a list of names;
    lockstep sim nodes).

    An episode that cannot be run (a server gone, a timeout) or that was disturbed (a lockstep
    command too late: its cost would depend on the machine's load) is retried up to ``retries`` times on
    the same pair, waiting up to ``server_timeout`` for the servers to come back each time; if it
    still fails its result carries the fault and a NaN cost, which the learners count as a failed
    rollout. ``episodes_per_pair`` counts what each pair ran."""

    def __init__(self, namespace: str | Sequence[str] = "/tbtl", context: Context | None = None,
                 config: PhysicsConfig | None = None, duration: float = EPISODE_DURATION,
                 server_timeout: float = 20.0, retries: int = 2, episode_timeout: float | None = None) -> None:
        period = (config or PhysicsConfig()).control_period
        namespaces = [namespace] if isinstance(namespace, str) else list(namespace)
        if not namespaces or len(set(namespaces)) != len(namespaces):
            raise ValueError(f"give one or more distinct namespaces, got {namespaces}")
        self.commanders = []
        try:
            for k, name in enumerate(namespaces):
                self.commanders.append(EpisodeCommander(name, node_name=f"ros_evaluator_{k}", context=context,
                                                        control_period=period))
            for commander in self.commanders:
                commander.wait_for_servers(server_timeout)
        except EpisodeError:
            self.close()
            raise
        self.episodes_per_pair = {c.namespace: 0 for c in self.commanders}
        self._lock = threading.Lock()
        self.duration = duration
        self.server_timeout = server_timeout
        self.retries = retries
        self.episode_timeout = episode_timeout
        self.failures = 0  # episodes given up on
        self.interrupted = threading.Event()

    def interrupt(self) -> None:
        """Stop: the running and every later episode ends at once; ``evaluate`` raises EvaluationInterrupted."""
        self.interrupted.set()
        for commander in self.commanders:
            commander.interrupt()

    def _run(self, job: RolloutJob, commander: EpisodeCommander) -> EpisodeResult:
        error = None
        with self._lock:
            self.episodes_per_pair[commander.namespace] += 1
        for attempt in range(self.retries + 1):
            try:
                if attempt:
                    commander.wait_for_servers(self.server_timeout)
                commander.reset_task(job.variant)
                commander.set_policy(job.weights)
                return commander.run_episode(self.duration, timeout=self.episode_timeout, refuse_late=True)
            except EpisodeError as caught:
                if self.interrupted.is_set():
                    raise EvaluationInterrupted(f"rollouts over ROS interrupted: {caught}") from None
                error = caught
                commander.node.get_logger().warn(f"episode attempt {attempt + 1} of {self.retries + 1}: {caught}")
        with self._lock:
            self.failures += 1
        nan = float("nan")
        return EpisodeResult(job.variant.family, nan, nan, nan, False, False, nan, nan, 0, 0,
                             f"episode failed after {self.retries + 1} attempts: {error}")

    @property
    def description(self) -> str:
        return f"ROS ({len(self.commanders)} sim+policy pairs)"

    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        other = sorted({job.policy for job in jobs} - {"rbf_pd"})
        if other:
            raise ValueError(f"the policy node runs RBF+PD policies only; {other} run in-process or in a pool")
        if self.interrupted.is_set():
            raise EvaluationInterrupted("the ROS evaluator was interrupted (stopping)")
        if len(self.commanders) == 1:
            return [self._run(job, self.commanders[0]) for job in jobs]
        todo: queue.SimpleQueue = queue.SimpleQueue()
        for item in enumerate(jobs):
            todo.put(item)
        results: list[EpisodeResult | None] = [None] * len(jobs)

        def work(commander: EpisodeCommander) -> None:
            while not self.interrupted.is_set():
                try:
                    index, job = todo.get_nowait()
                except queue.Empty:
                    return
                try:
                    results[index] = self._run(job, commander)
                except EvaluationInterrupted:
                    return

        threads = [threading.Thread(target=work, args=(c,), daemon=True) for c in self.commanders]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        if self.interrupted.is_set():
            raise EvaluationInterrupted("rollouts over ROS interrupted (stopping): the batch is incomplete")
        return results

    def close(self) -> None:
        for commander in self.commanders:
            commander.close()
