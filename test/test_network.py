"""Nobody else commands the arm: tbtl's nodes are restricted to their host by default.

The test creates two network namespaces joined by a veth pair with addresses of their own (all
traffic stays between those two addresses and each namespace's loopback) and removes them after.
sim_node and policy_node run in one with ROS's own defaults (no ROS_AUTOMATIC_DISCOVERY_RANGE); a
peer in the other, a plain rclpy program with ROS's defaults that names the nodes' address in
ROS_STATIC_PEERS, tries to discover them and to run an episode. By default it can do neither (with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` alone it could: measured); with the opt-in
``TBTL_DDS_INTERFACE`` naming the nodes' end of the veth pair it can do both.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap

import pytest
from ros_support import command, new_domain_id, wait_until

pytestmark = pytest.mark.ros

PEER = textwrap.dedent("""
    import json, sys, time
    import rclpy
    from rclpy.action import ActionClient
    from tbtl_msgs.action import RunEpisode
    rclpy.init()
    node = rclpy.create_node("peer")
    deadline = time.monotonic() + float(sys.argv[1])
    seen = False
    while time.monotonic() < deadline and not seen:
        rclpy.spin_once(node, timeout_sec=0.2)
        seen = ("sim_node", "/tbtl") in node.get_node_names_and_namespaces()
    ran = False
    client = ActionClient(node, RunEpisode, "/tbtl/run_episode")
    if client.wait_for_server(timeout_sec=max(deadline - time.monotonic(), 0.1) + 2.0):
        goal = client.send_goal_async(RunEpisode.Goal(duration=0.2))
        rclpy.spin_until_future_complete(node, goal, timeout_sec=10.0)
        if goal.done() and goal.result().accepted:
            result = goal.result().get_result_async()
            rclpy.spin_until_future_complete(node, result, timeout_sec=20.0)
            ran = result.done() and result.result().result.result.ticks > 0
    print(json.dumps({"discovered": seen, "ran_episode": ran}), flush=True)
""")


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True)


@pytest.fixture
def two_hosts():
    """(nodes' namespace, peer's namespace, nodes' interface, nodes' address); removed afterwards."""
    if shutil.which("ip") is None or os.geteuid() != 0:
        pytest.skip("creating network namespaces needs root and iproute2 (ip)")
    tag = os.getpid() % 10000
    nodes, peer, a, b = f"tbtl_n{tag}", f"tbtl_p{tag}", f"tbn{tag}", f"tbp{tag}"
    subnet = f"10.{100 + tag % 100}.{tag // 100 % 250}"
    made = _ip("netns", "add", nodes)
    if made.returncode:
        pytest.skip(f"cannot create network namespaces here: {made.stderr.strip()}")
    try:
        steps = [("netns", "add", peer), ("link", "add", a, "type", "veth", "peer", "name", b),
                 ("link", "set", a, "netns", nodes), ("link", "set", b, "netns", peer),
                 ("-n", nodes, "addr", "add", f"{subnet}.1/24", "dev", a),
                 ("-n", peer, "addr", "add", f"{subnet}.2/24", "dev", b)]
        for ns, dev in ((nodes, a), (peer, b)):
            steps += [("-n", ns, "link", "set", "lo", "up"), ("-n", ns, "link", "set", dev, "up"),
                      ("-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)]  # DDS discovery's multicast
        for step in steps:
            done = _ip(*step)
            assert done.returncode == 0, (step, done.stderr)
        yield nodes, peer, a, f"{subnet}.1"
    finally:
        _ip("netns", "del", nodes)
        _ip("netns", "del", peer)


def _ros_defaults(domain: int, **extra: str) -> dict[str, str]:
    """The environment of a program started by hand with ROS's defaults (nothing of tbtl's or the tests')."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_AUTOMATIC", "FASTRTPS", "FASTDDS", "TBTL_DDS"))}
    return {**env, "ROS_DOMAIN_ID": str(domain), "PYTHONUNBUFFERED": "1", **extra}


@pytest.mark.parametrize("opt_in", [False, True], ids=["default", "opt_in"])
def test_a_peer_on_another_host_cannot_discover_or_command_the_nodes_unless_opted_in(two_hosts, tmp_path, opt_in):
    nodes_ns, peer_ns, interface, address = two_hosts
    domain = new_domain_id()
    env = _ros_defaults(domain, **({"TBTL_DDS_INTERFACE": interface} if opt_in else {}))
    inside = ["ip", "netns", "exec", nodes_ns]
    sim = _start([*inside, *command("sim_node", "tbtl_sim.ros.sim_node"), "--ros-args", "-p", "family:=reach"],
                 env, tmp_path / "sim_node.out")
    policy = _start([*inside, *command("policy_node", "tbtl_policy.ros.policy_node")], env, tmp_path / "policy.out")
    try:
        wait_until(lambda: "ready" in (tmp_path / "sim_node.out").read_text(), 30.0, "sim_node ready")
        (tmp_path / "peer.py").write_text(PEER)
        peer = subprocess.run(["ip", "netns", "exec", peer_ns, sys.executable, str(tmp_path / "peer.py"), "8"],
                              env=_ros_defaults(domain, ROS_STATIC_PEERS=address), capture_output=True, text=True,
                              timeout=90)
    finally:
        for process in (policy, sim):
            process.terminate()
            process.wait(20)
    outcome = json.loads(peer.stdout.strip().splitlines()[-1]) if peer.stdout.strip() else {}
    assert outcome == {"discovered": opt_in, "ran_episode": opt_in}, (peer.stdout, peer.stderr)


def _start(argv: list[str], env: dict[str, str], log) -> subprocess.Popen:
    with open(log, "w") as out:
        return subprocess.Popen(argv, env=env, stdout=out, stderr=subprocess.STDOUT)
