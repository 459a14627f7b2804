"""The evaluator over ROS: rollout jobs run as lockstep episodes on a sim_node + policy_node pair."""

from __future__ import annotations

from collections.abc import Sequence

from rclpy.context import Context

from tbtl_learner.commander import EpisodeCommander, EpisodeError
from tbtl_learner.evaluation import RolloutJob
from tbtl_sim.episode import EpisodeResult
from tbtl_sim.physics import PhysicsConfig
from tbtl_sim.tasks import EPISODE_DURATION


class RosEvaluator:
    """Runs jobs over ROS on one sim+policy pair under ``namespace`` (lockstep sim node).

    An episode that cannot be run (a server gone, a timeout) is retried up to ``retries`` times,
    waiting up to ``server_timeout`` for the servers to come back each time; if it still fails its
    result carries the fault and a NaN cost, which the learners count as a failed rollout."""

    def __init__(self, namespace: str = "/tbtl", context: Context | None = None,
                 config: PhysicsConfig | None = None, duration: float = EPISODE_DURATION,
                 server_timeout: float = 20.0, retries: int = 2, episode_timeout: float | None = None) -> None:
        period = (config or PhysicsConfig()).control_period
        self.commander = EpisodeCommander(namespace, context=context, control_period=period)
        self.commander.wait_for_servers(server_timeout)
        self.duration = duration
        self.server_timeout = server_timeout
        self.retries = retries
        self.episode_timeout = episode_timeout
        self.failures = 0  # episodes given up on

    def _run(self, job: RolloutJob) -> EpisodeResult:
        error = None
        for attempt in range(self.retries + 1):
            try:
                if attempt:
                    self.commander.wait_for_servers(self.server_timeout)
                self.commander.reset_task(job.variant, job.seed)
                self.commander.set_policy(job.weights)
                return self.commander.run_episode(self.duration, timeout=self.episode_timeout)
            except EpisodeError as caught:
                error = caught
        self.failures += 1
        nan = float("nan")
        return EpisodeResult(job.variant.family, nan, nan, nan, False, False, nan, nan, 0, 0,
                             f"episode failed after {self.retries + 1} attempts: {error}")

    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        other = sorted({job.policy for job in jobs} - {"rbf_pd"})
        if other:
            raise ValueError(f"the policy node runs RBF+PD policies only; {other} run in-process or in a pool")
        return [self._run(job) for job in jobs]

    def close(self) -> None:
        self.commander.close()
