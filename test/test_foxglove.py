"""``tbtl view``: a Foxglove WebSocket server, tested with a client that speaks Foxglove's protocol.

The client lists the advertised channels, subscribes to all of them and decodes what arrives (JSON
channels as JSON, the 3D scene as protobuf with the schema the server advertised), live during an
episode of the real nodes and from a recorded bag; the shipped layout plots only fields that arrive.
"""

from __future__ import annotations

import asyncio
import base64
import json
import re
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import websockets
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from ros_support import command, new_domain_id, node_process, ros_env, start_policy, start_sim

from tbtl_learner.core.rollout import InProcessRollout
from tbtl_learner.ros.bags import write_episode_bag
from tbtl_learner.ros.commander import EpisodeCommander, init_context
from tbtl_msgs.msg import LearningProgress
from tbtl_sim.core.tasks import source_variants

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
LAYOUT = ROOT / "src" / "tbtl_bringup" / "config" / "foxglove_layout.json"
CHANNELS = {"/tbtl/scene", "/tbtl/arm_state", "/tbtl/ee_accel_cmd", "/tbtl/learner/progress"}


def bic_weights() -> np.ndarray:
    w = np.zeros((28, 2))
    w[26], w[27] = 400.0, 40.0
    return w


def start_view(domain: int, log_dir: Path, *args: str):
    view = node_process([*command("tbtl", "tbtl_learner.tools.cli"), "view", "--port", "0", *args], domain, log_dir,
                        "view")
    deadline = time.monotonic() + 30.0
    while not (match := re.search(r"ws://127\.0\.0\.1:(\d+)", view.log())):
        assert view.running() and time.monotonic() < deadline, view.log()
        time.sleep(0.1)
    return view, int(match.group(1))


def _scene_class(channel: dict):
    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


async def _listen(port: int, seconds: float, until=None) -> tuple[dict, dict]:
    """(channels by topic, decoded messages by topic) received within ``seconds`` (or until ``until(msgs)``)."""
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]) as ws:
        channels: dict[str, dict] = {}
        while set(channels) != CHANNELS:
            frame = json.loads(await asyncio.wait_for(ws.recv(), 10.0))
            if frame["op"] == "advertise":
                channels.update({c["topic"]: c for c in frame["channels"]})
        by_subscription = {k: c for k, c in enumerate(channels.values(), start=1)}
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": k, "channelId": c["id"]} for k, c in by_subscription.items()]}))
        scene = _scene_class(channels["/tbtl/scene"])
        messages: dict[str, list] = {t: [] for t in channels}
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not (until and until(messages)):
            try:
                frame = await asyncio.wait_for(ws.recv(), max(deadline - time.monotonic(), 0.01))
            except TimeoutError:
                break
            if isinstance(frame, bytes) and frame[0] == 0x01:  # message data: op, subscription, log time, payload
                channel = by_subscription[int.from_bytes(frame[1:5], "little")]
                payload = frame[13:]
                decoded = scene.FromString(payload) if channel["encoding"] == "protobuf" else json.loads(payload)
                messages[channel["topic"]].append(decoded)
        return channels, messages


def test_live_view_streams_the_scene_the_states_commands_and_progress_of_an_episode(tmp_path):
    domain = new_domain_id()
    sim, policy = start_sim(domain, tmp_path, "family:=bic"), start_policy(domain, tmp_path)
    view, port = start_view(domain, tmp_path)
    context = init_context(domain)
    commander = EpisodeCommander(context=context, node_name="view_commander")
    node = rclpy.create_node("progress_publisher", context=context)
    progress = node.create_publisher(LearningProgress, "/tbtl/learner/progress", 10)
    try:
        commander.wait_for_servers(30.0)
        commander.reset_task(source_variants("bic", 1)[0])
        commander.set_policy(bic_weights())

        def drive() -> None:
            time.sleep(2.0)  # the client has subscribed
            commander.run_episode()
            for generation in range(1, 4):
                progress.publish(LearningProgress(run_id="bic__tensor__0", family="bic", method="tensor",
                                                  generation=generation, rollouts_used=16 * generation,
                                                  mean_cost=-100.0 * generation, success_rate=0.25 * generation))
                time.sleep(0.1)

        driver = threading.Thread(target=drive, daemon=True)
        driver.start()
        channels, messages = asyncio.run(_listen(port, 60.0, until=lambda m: len(m["/tbtl/learner/progress"]) >= 3))
        driver.join(30.0)
        assert view.running(), view.log()
    finally:
        node.destroy_node()
        commander.close()
        rclpy.try_shutdown(context=context)
        for process in (view, policy, sim):
            process.stop()
    assert channels["/tbtl/scene"]["schemaName"] == "foxglove.SceneUpdate"
    scenes = messages["/tbtl/scene"]
    assert scenes, "no scene message"
    entity = scenes[-1].entities[0]
    assert entity.frame_id == "tbtl_home" and len(entity.spheres) >= 2 and len(entity.cubes) == 1  # ee, ball; cup
    states = [m for m in messages["/tbtl/arm_state"] if m["in_episode"]]
    assert len(states) > 100 and [s["tick"] for s in states[:50]] == sorted(s["tick"] for s in states[:50])
    assert {"x", "z", "xdot", "zdot", "episode_time"} <= set(states[0])
    assert len(messages["/tbtl/ee_accel_cmd"]) > 100 and {"ax", "az"} <= set(messages["/tbtl/ee_accel_cmd"][0])
    assert [p["generation"] for p in messages["/tbtl/learner/progress"]] == [1, 2, 3]
    # The shipped layout plots fields that arrive, on channels the server advertises.
    layout = json.loads(LAYOUT.read_text())
    for panel, config in layout["configById"].items():
        for path in config.get("paths", []):
            topic, field = path["value"].rsplit(".", 1)
            received = messages[topic] or [{}]
            assert field in received[-1] or (topic == "/tbtl/learner/progress" and field == "best_cost"), (panel, path)
        for topic in config.get("topics", {}):
            assert topic in channels, (panel, topic)


def test_view_streams_a_recorded_bag(tmp_path):
    variant = source_variants("bic", 1)[0]
    rollout = InProcessRollout()
    write_episode_bag(rollout(variant, bic_weights()), variant, tmp_path / "bag", rollout.control_period)
    view, port = start_view(new_domain_id(), tmp_path, "--bag", str(tmp_path / "bag"), "--rate", "2", "--loop")
    try:
        _, messages = asyncio.run(_listen(port, 30.0, until=lambda m: len(m["/tbtl/arm_state"]) >= 200))
    finally:
        view.stop()
    assert len(messages["/tbtl/arm_state"]) >= 200 and len(messages["/tbtl/ee_accel_cmd"]) >= 150
    assert messages["/tbtl/scene"] and messages["/tbtl/scene"][0].entities[0].frame_id == "tbtl_home"
    out = subprocess.run([*command("tbtl", "tbtl_learner.tools.cli"), "view", "--bag", str(tmp_path / "none")],
                         env=ros_env(new_domain_id()), capture_output=True, text=True, timeout=60)
    assert out.returncode != 0 and "not a rosbag2 folder" in out.stderr, out.stderr
