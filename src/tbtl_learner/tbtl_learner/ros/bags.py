"""Standard rosbag2 bags (MCAP storage) written with the ``rosbags`` library.

Messages are stored as the CDR bytes that DDS carries (what ``ros2 bag record`` stores), so
``ros2 bag info/play``, Foxglove and ``rosbags`` read them. The tbtl_msgs definitions are
registered from the installed ``.msg`` files so the bag embeds their schemas. As rosbag2 does,
metadata.yaml holds each topic's offered QoS profiles (those of its publishers when recorded) and
the distribution (``ros_distro: jazzy``; rosbags writes its own name there, which is corrected on
close), so a player can offer what the recording's publishers offered (:func:`playback_qos`).
"""

from __future__ import annotations

import importlib
import os
import re
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from geometry_msgs.msg import AccelStamped
from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.serialization import serialize_message
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer, WriterError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from tbtl_msgs.msg import ArmState
from tbtl_policy.ros.policy_node import COMMAND_QOS
from tbtl_sim.core.episode import Episode
from tbtl_sim.core.tasks import TaskVariant
from tbtl_sim.ros.messages import FRAME_ID, scene_markers, stamp
from tbtl_sim.ros.sim_node import MARKER_QOS

ROS_DISTRO = os.environ.get("ROS_DISTRO") or "jazzy"  # the distribution whose message definitions the bags hold


class BagError(RuntimeError):
    """A bag could not be written or read (the message says why)."""


def typestore():
    """The ROS 2 Jazzy typestore plus tbtl_msgs' message types."""
    store = get_typestore(Stores.ROS2_JAZZY)
    share = Path(get_package_share_directory("tbtl_msgs")) / "msg"
    types = {}
    for path in sorted(share.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"tbtl_msgs/msg/{path.stem}"))
    store.register(types)
    return store


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Type`` (``ValueError`` if it cannot be imported)."""
    try:
        package, kind, name = type_name.split("/")
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
        raise ValueError(f"cannot import message type {type_name!r}") from None


class BagWriter:
    """Writes serialized messages to a new MCAP rosbag2 folder; use as a context manager."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists already; choose a new output folder")
        parent = self.path.resolve().parent
        if not parent.is_dir():
            raise BagError(f"cannot write {self.path}: folder {parent} does not exist")
        self._store = typestore()
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        try:
            self._writer.open()
        except (OSError, WriterError) as error:
            raise BagError(f"cannot write {self.path}: {error}") from error

    def add_topic(self, topic: str, type_name: str, offered_qos: list[QoSProfile] = ()) -> None:
        """A topic to write; ``offered_qos``: the QoS profiles its publishers offer (stored as rosbag2 does)."""
        if topic not in self._connections:
            self._connections[topic] = self._writer.add_connection(
                topic, type_name, typestore=self._store, offered_qos_profiles=[qos_record(q) for q in offered_qos])
            self.counts[topic] = 0

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        try:
            self._writer.write(self._connections[topic], int(timestamp_ns), data)
        except OSError as error:
            raise BagError(f"writing {self.path} failed: {error}") from error
        self.counts[topic] += 1

    def close(self) -> None:
        """Finalise the bag (MCAP summary, metadata.yaml); ``BagError`` when the disk refuses."""
        try:
            self._writer.close()
            metadata = self.path / "metadata.yaml"
            metadata.write_text(metadata.read_text().replace("ros_distro: rosbags", f"ros_distro: {ROS_DISTRO}"))
        except OSError as error:
            raise BagError(f"finalising {self.path} failed: {error}") from error

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_episode_bag(episode: Episode, variant: TaskVariant, path: str | Path, control_period: float,
                      marker_every: int = 4, start_ns: int = 0) -> dict[str, int]:
    """Record an episode as the live system would publish it: ``/tbtl/arm_state`` every tick,
    ``/tbtl/ee_accel_cmd`` for every executed command, ``/tbtl/markers`` every ``marker_every`` ticks."""
    traj = episode.trajectory
    period_ns = int(round(control_period * 1e9))
    with BagWriter(path) as bag:
        bag.add_topic("/tbtl/arm_state", "tbtl_msgs/msg/ArmState", [qos_profile_sensor_data])  # as sim_node
        bag.add_topic("/tbtl/ee_accel_cmd", "geometry_msgs/msg/AccelStamped", [COMMAND_QOS])  # as policy_node
        bag.add_topic("/tbtl/markers", "visualization_msgs/msg/MarkerArray", [MARKER_QOS])
        for k in range(len(traj.times)):
            t_ns = start_ns + (k + 1) * period_ns
            state = ArmState(episode_time=float(traj.times[k]), tick=k, episode_id=1,
                             in_episode=k < len(traj.actions),
                             position=traj.ee_position[k].tolist(), velocity=traj.ee_velocity[k].tolist())
            state.header.stamp, state.header.frame_id = stamp(t_ns), FRAME_ID
            bag.write("/tbtl/arm_state", t_ns, serialize_message(state))
            if k < len(traj.actions):
                cmd = AccelStamped()
                cmd.header.stamp, cmd.header.frame_id = stamp(t_ns), FRAME_ID
                cmd.accel.linear.x, cmd.accel.linear.z = (float(a) for a in traj.actions[k])
                bag.write("/tbtl/ee_accel_cmd", t_ns, serialize_message(cmd))
            if marker_every and k % marker_every == 0:
                markers = scene_markers(variant, traj.ee_position[k], traj.ball_position[k],
                                        float(traj.string_stretch[k]), stamp(t_ns))
                bag.write("/tbtl/markers", t_ns, serialize_message(markers))
        return dict(bag.counts)


def _qos_time(duration: Duration) -> QosTime:
    return QosTime(*divmod(int(duration.nanoseconds), 1_000_000_000))


def qos_record(profile: QoSProfile) -> Qos:
    """An rclpy QoS profile as the record rosbag2 stores in ``offered_qos_profiles``."""
    return Qos(QosHistory(int(profile.history)), int(profile.depth), QosReliability(int(profile.reliability)),
               QosDurability(int(profile.durability)), _qos_time(profile.deadline), _qos_time(profile.lifespan),
               QosLiveliness(int(profile.liveliness)), _qos_time(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


def playback_qos(records: list[Qos], depth: int = 100) -> QoSProfile:
    """The QoS to republish a topic with, from its recorded offered profiles (as ``ros2 bag play``):
    reliable only if every recorded publisher was, transient local likewise; no records: reliable."""
    reliable = all(r.reliability == QosReliability.RELIABLE for r in records)
    transient = bool(records) and all(r.durability == QosDurability.TRANSIENT_LOCAL for r in records)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
                      liveliness=LivelinessPolicy.AUTOMATIC)


def bag_info(path: str | Path) -> dict:
    """Summary of a bag: storage, duration, and per topic its type and message count."""
    path = Path(path)
    if not (path / "metadata.yaml").is_file():
        raise BagError(f"{path} is not a rosbag2 folder (no metadata.yaml)")
    with Reader(path) as reader:
        topics = {c.topic: {"type": c.msgtype, "count": c.msgcount,
                            "offered_qos": list(getattr(c.ext, "offered_qos_profiles", []))}
                  for c in reader.connections}
        return {
            "path": str(path),
            "ros_distro": reader.ros_distro,
            "storage": _storage_identifier(path / "metadata.yaml"),
            "files": sorted(p.name for p in path.iterdir() if p.name != "metadata.yaml"),
            "messages": reader.message_count,
            "start_ns": reader.start_time if reader.message_count else 0,
            "end_ns": reader.end_time if reader.message_count else 0,
            "duration_s": (reader.duration / 1e9) if reader.message_count else 0.0,
            "topics": topics,
        }


def _storage_identifier(metadata: Path) -> str:
    match = re.search(r"storage_identifier:\s*(\S+)", metadata.read_text())
    return match.group(1) if match else "unknown"


def raw_messages(path: str | Path, topics: list[str] | None = None):
    """(topic, type, timestamp ns, CDR bytes) of every message (of ``topics``), in time order."""
    with Reader(Path(path)) as reader:
        connections = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, timestamp, raw in reader.messages(connections=connections):
            yield conn.topic, conn.msgtype, timestamp, bytes(raw)


def read_messages(path: str | Path, topic: str) -> list:
    """Deserialized messages of one topic (rosbags message objects)."""
    store = typestore()
    with Reader(Path(path)) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return [store.deserialize_cdr(raw, conn.msgtype) for conn, _, raw in reader.messages(connections=connections)]
