"""The evaluator factory: the one place that knows every evaluator (not the interface module: imports point down).

It sits with the ROS adapters, above the core and beside the engines, because the learner node needs it;
it imports no rclpy (nor ray) unless that evaluator is asked for.

``make_evaluator(kind)`` builds ``inprocess`` and ``pool`` (tbtl_learner.core.evaluation), ``ray``
(tbtl_learner.engines.ray_evaluator: Ray actors, local or ``address=`` a cluster) or ``ros``
(tbtl_learner.ros.ros_evaluator: sim+policy pairs over DDS, ``namespace=`` one or a list). Ray and
rclpy are imported only when their evaluator is asked for.
"""

from __future__ import annotations

from tbtl_learner.core.evaluation import EVALUATOR_KINDS, Evaluator, InProcessEvaluator, ProcessPoolEvaluator


def make_evaluator(kind: str = "inprocess", workers: int | None = None, **options) -> Evaluator:
    """The evaluator called ``kind``; ``options`` go to its constructor (``config=`` the PhysicsConfig)."""
    if kind == "inprocess":
        return InProcessEvaluator(**options)
    if kind == "pool":
        return ProcessPoolEvaluator(workers, **options)
    if kind == "ray":
        from tbtl_learner.engines.ray_evaluator import RayEvaluator

        return RayEvaluator(workers, **options)
    if kind == "ros":
        from tbtl_learner.ros.ros_evaluator import RosEvaluator

        return RosEvaluator(**options)
    raise ValueError(f"unknown evaluator {kind!r}; expected one of {', '.join(EVALUATOR_KINDS)}")
