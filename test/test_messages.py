"""The generated tbtl_msgs types carry the policy core's message fields unchanged."""

import numpy as np

from tbtl_msgs.action import Learn, RunEpisode
from tbtl_msgs.msg import ArmState, EpisodeResult, LearningProgress, PolicyWeights, TaskSpec
from tbtl_msgs.srv import ContextualPolicy, DescribeLatentSkills, LoadLatentSkills, ResetTask, SaveLatentSkills, SetPolicy
from tbtl_policy.core.network import weights_from_message_fields, weights_to_message_fields


def test_policy_weights_round_trip_through_the_ros_message():
    w = np.arange(56, dtype=float).reshape(28, 2) / 10.0
    msg = PolicyWeights(**weights_to_message_fields(w, 1.0 / 120.0))
    fields = {name: getattr(msg, name) for name in weights_to_message_fields(w, 1.0 / 120.0)}
    assert np.array_equal(weights_from_message_fields(**fields).weights, w)


def test_all_interfaces_exist():
    state = ArmState(position=[0.1, 0.2], velocity=[0.0, -1.0], episode_time=0.5, tick=60)
    assert list(state.position) == [0.1, 0.2]
    TaskSpec(family="bic", parameter_names=["string_length", "ball_mass"], parameter_values=[0.3, 0.1])
    EpisodeResult(cost=-1.0, success=True)
    LearningProgress(run_id="bic__tensor__0")
    for srv in (ResetTask, SetPolicy, SaveLatentSkills, LoadLatentSkills, DescribeLatentSkills, ContextualPolicy):
        srv.Request(), srv.Response()
    for action in (RunEpisode, Learn):
        action.Goal(), action.Result(), action.Feedback()
