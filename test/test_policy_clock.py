"""The policy node on the wall clock answers a driver whose clock is off: a state is judged by how old it is when it
arrives (by the node's own clock), not by its stamp."""

from __future__ import annotations

import contextlib
import time

import numpy as np
import pytest
from geometry_msgs.msg import AccelStamped
from rclpy import try_shutdown
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from ros_support import command, new_domain_id, node_process, spinning_node, wait_until

from tbtl_learner.ros.commander import call_service, init_context
from tbtl_msgs.msg import ArmState, PolicyWeights
from tbtl_msgs.srv import SetPolicy
from tbtl_policy.core.network import weights_to_message_fields

pytestmark = pytest.mark.ros
DT = 1.0 / 120.0
RELIABLE = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)


@contextlib.contextmanager
def loaded_policy(tmp_path, namespace: str, *arguments: str):
    """A policy node process in ``namespace`` (with more ``--ros-args`` ``arguments``) on a domain of its own, loaded
    (:func:`commands_of_a_loaded_policy`); yields (this test's node, the commands, the process), which must then
    stop with exit code 0."""
    domain = new_domain_id()
    policy = node_process([*command("policy_node", "tbtl_policy.ros.policy_node"), "--ros-args", "-r",
                           f"__ns:={namespace}", *arguments], domain, tmp_path, f"policy_{namespace.strip('/')}")
    context = init_context(domain)
    try:
        with spinning_node("driver", context) as node:
            yield node, commands_of_a_loaded_policy(node, namespace), policy
    finally:
        try_shutdown(context=context)
        code = policy.stop()
    assert code == 0, policy.log()


def commands_of_a_loaded_policy(node, namespace: str) -> list[AccelStamped]:
    """Load the policy node in ``namespace`` with a PD law on its gains alone (kp 400, kd 40; no basis weights) and
    collect its commands: the list fills as they arrive."""
    commands: list[AccelStamped] = []
    node.create_subscription(AccelStamped, f"{namespace}/ee_accel_cmd", commands.append, RELIABLE)
    set_policy = node.create_client(SetPolicy, f"{namespace}/set_policy")
    assert set_policy.wait_for_service(timeout_sec=30.0)
    w = np.zeros((28, 2))
    w[26], w[27] = 400.0, 40.0
    assert call_service(set_policy, SetPolicy.Request(weights=PolicyWeights(**weights_to_message_fields(w, DT))),
                        10.0).success
    return commands


def test_states_stamped_by_a_clock_two_seconds_off_are_answered_every_tick_with_their_own_stamps(tmp_path):
    """A driver on another machine: its states are stamped by its clock, 2 s behind or 2 s ahead of the node's. At the
    control rate, 120 states of each are answered (each command carrying its state's stamp), as those of a driver on
    the node's own clock; a state that then stops coming is answered once, not again from an old stamp. Judged by
    stamp against the node's clock (the state's stamp at most half a period before the tick), the states 2 s behind
    got no command at all."""
    with loaded_policy(tmp_path, "/wall") as (node, commands, _policy):
        states = node.create_publisher(ArmState, "/wall/arm_state", qos_profile_sensor_data)
        wait_until(lambda: states.get_subscription_count() > 0, 20.0, "the policy's state subscription")
        answered = {}
        for offset in (-2.0, 2.0, 0.0):
            stamps = set()
            for k in range(120):
                state = ArmState(in_episode=True, tick=k, episode_time=k * DT, position=[0.01, 0.0],
                                 velocity=[0.0, 0.0])
                state.header.stamp = (node.get_clock().now() + Duration(seconds=offset)).to_msg()
                stamps.add((state.header.stamp.sec, state.header.stamp.nanosec))
                states.publish(state)
                time.sleep(DT)
            time.sleep(0.3)
            got = [(c.header.stamp.sec, c.header.stamp.nanosec) for c in commands]
            answered[offset] = len(stamps & set(got))
            assert len(got) == len(set(got)), "a state was answered twice"
            commands.clear()
        print(f"answered of 120 states, by clock offset: {answered}")
        assert answered[-2.0] >= 100 and answered[2.0] >= 100, answered  # at least 100 of 120 ticks
        assert abs(answered[-2.0] - answered[0.0]) <= 12 and abs(answered[2.0] - answered[0.0]) <= 12, answered
        time.sleep(0.5)
        assert commands == [], "a state that stopped coming was answered again"


def test_a_lockstep_policy_on_the_wall_clock_answers_every_state_on_arrival_and_reads_no_clock(tmp_path):
    """lockstep:=true without sim time (what scripts/ros_workers.sh runs): 20 states in bursts of 4 published back to
    back, stamped as a lockstep sim stamps its ticks (from 0), get 20 commands, one per state with its stamp (a
    rate loop answers only the newest state of a burst at its next tick); a state sent again is not answered again;
    the node subscribes to no /clock."""
    with loaded_policy(tmp_path, "/ls", "-p", "lockstep:=true") as (node, commands, policy):
        states = node.create_publisher(ArmState, "/ls/arm_state", RELIABLE)
        wait_until(lambda: states.get_subscription_count() > 0, 20.0, "the policy's state subscription")
        wait_until(lambda: node.count_publishers("/ls/ee_accel_cmd") > 0, 20.0, "the policy's command publisher")
        assert node.count_subscribers("/clock") == 0
        sent = []
        for k in range(1, 21):
            state = ArmState(in_episode=True, tick=k, episode_time=k * DT, position=[0.01, 0.0], velocity=[0.0, 0.0])
            state.header.stamp.nanosec = int(k * DT * 1e9)
            sent.append(state)
            states.publish(state)
            if k % 4 == 0:  # bursts of 4 (the subscription keeps the last 5: sensor-data QoS)
                time.sleep(0.05)
        wait_until(lambda: len(commands) >= 20, 10.0, "a command for each of the 20 states")
        states.publish(sent[-1])
        time.sleep(0.5)
        assert [c.header.stamp.nanosec for c in commands] == [s.header.stamp.nanosec for s in sent]
    assert "each state answered on arrival" in policy.log()
