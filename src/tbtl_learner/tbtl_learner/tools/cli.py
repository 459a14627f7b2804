"""``tbtl``: inspect the live system and record bags where ros2cli and rosbag2 are not installed.

    tbtl topics                               names and types of the topics on the graph
    tbtl echo TOPIC [--once] [--field F]      messages as YAML, like ``ros2 topic echo``
    tbtl hz TOPIC [--window N]                receive rate, like ``ros2 topic hz``
    tbtl record [TOPICS...] -o DIR            a rosbag2 bag in MCAP storage (default: all /tbtl topics);
                                              prints "matched TOPIC" once a publisher of TOPIC is connected
    tbtl bag info DIR                         what a bag holds

Uses the environment's ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE like any ROS 2 tool.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time

import numpy as np
import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from tbtl_learner.ros.bags import BagError, BagWriter, bag_info, message_class

DISCOVERY_WAIT = 2.0  # s, how long to wait for a topic to appear on the graph


# ----------------------------------------------------------------------------------- YAML
def _scalar(value) -> str:
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, float | np.floating):
        return repr(float(value))
    if isinstance(value, bytes):
        return repr(value)
    return str(value)


def to_yaml(msg, indent: int = 0) -> str:
    """A message as YAML in the layout of ``ros2 topic echo``."""
    pad = "  " * indent
    lines = []
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, "get_fields_and_field_types"):
            lines.append(f"{pad}{name}:")
            lines.append(to_yaml(value, indent + 1))
        elif isinstance(value, list | tuple | np.ndarray) or type(value).__name__ == "array":
            items = list(value)
            if not items:
                lines.append(f"{pad}{name}: []")
                continue
            lines.append(f"{pad}{name}:")
            for item in items:
                if hasattr(item, "get_fields_and_field_types"):
                    nested = to_yaml(item, indent + 2).lstrip()
                    lines.append(f"{pad}- {nested}" if "\n" not in nested else f"{pad}-\n{to_yaml(item, indent + 1)}")
                else:
                    lines.append(f"{pad}- {_scalar(item)}")
        else:
            lines.append(f"{pad}{name}: {_scalar(value)}")
    return "\n".join(lines)


def field(msg, path: str):
    """``msg.a.b`` for ``path`` "a.b" (``ValueError`` naming a missing field)."""
    value = msg
    for part in path.split("."):
        if not hasattr(value, part):
            raise ValueError(f"no field {part!r} in {type(value).__name__} (path {path!r})")
        value = getattr(value, part)
    return value


# ----------------------------------------------------------------------------------- graph
def _qos_for(node: Node, topic: str, depth: int = 100) -> QoSProfile:
    """Reliable when every publisher is reliable (so nothing is dropped), else best effort."""
    infos = node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    transient = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


def _topic_types(node: Node, wait: float = DISCOVERY_WAIT, want: list[str] | None = None) -> dict[str, str]:
    deadline = time.monotonic() + wait
    while True:
        rclpy.spin_once(node, timeout_sec=0.1)
        found = {name: types[0] for name, types in node.get_topic_names_and_types()}
        if want is not None and all(t in found for t in want):
            return found
        if time.monotonic() >= deadline:
            return found


def _resolve(node: Node, topic: str, wait: float) -> str:
    found = _topic_types(node, wait, want=[topic])
    if topic not in found:
        raise SystemExit(f"tbtl: topic {topic} not found on ROS_DOMAIN_ID's graph "
                         f"(known: {', '.join(sorted(found)) or 'none'})")
    return found[topic]


# ----------------------------------------------------------------------------------- commands
def cmd_topics(node: Node, args) -> int:
    for name, type_name in sorted(_topic_types(node, args.wait).items()):
        print(f"{name} [{type_name}]")
    return 0


def cmd_echo(node: Node, args) -> int:
    type_name = _resolve(node, args.topic, args.timeout)
    cls = message_class(type_name)
    received = []

    def on_message(msg) -> None:
        text = to_yaml(msg) if args.field is None else _echo_field(msg, args.field)
        print(text + "\n---", flush=True)
        received.append(1)

    node.create_subscription(cls, args.topic, on_message, _qos_for(node, args.topic, 10))
    deadline = time.monotonic() + args.timeout
    while rclpy.ok() and not (args.once and received):
        if args.once and time.monotonic() > deadline:
            print(f"tbtl: no message on {args.topic} within {args.timeout:g} s", file=sys.stderr)
            return 1
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0


def _echo_field(msg, path: str) -> str:
    value = field(msg, path)
    if hasattr(value, "get_fields_and_field_types"):
        return to_yaml(value)
    if isinstance(value, list | tuple | np.ndarray) or type(value).__name__ == "array":
        return "\n".join(f"- {_scalar(v)}" for v in value)
    return _scalar(value)


def cmd_hz(node: Node, args) -> int:
    type_name = _resolve(node, args.topic, args.wait)
    arrivals: list[float] = []
    node.create_subscription(message_class(type_name), args.topic, lambda _: arrivals.append(time.monotonic()),
                             _qos_for(node, args.topic, 100))
    started = time.monotonic()
    next_report = started + 1.0
    while rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.05)
        now = time.monotonic()
        if now >= next_report:
            next_report += 1.0
            window = np.diff(arrivals[-args.window:])
            if len(window):
                print(f"average rate: {1.0 / window.mean():.3f}\n\tmin: {window.min():.3f}s max: {window.max():.3f}s "
                      f"std dev: {window.std():.5f}s window: {len(window) + 1}", flush=True)
            else:
                print("no new messages", flush=True)
        if args.duration is not None and now - started >= args.duration:
            return 0 if len(arrivals) > 1 else 1
    return 0


def cmd_record(node: Node, args) -> int:
    graph = _topic_types(node, args.wait, want=args.topics or None)
    topics = args.topics or sorted(t for t in graph if t.startswith("/tbtl/") and not _is_action_topic(t))
    missing = [t for t in topics if t not in graph]
    if missing:
        raise SystemExit(f"tbtl record: topics not on the graph: {', '.join(missing)}")
    if not topics:
        raise SystemExit("tbtl record: no /tbtl topics on the graph; is the system running on this ROS_DOMAIN_ID?")
    try:
        bag = BagWriter(args.output)
    except BagError as error:
        raise SystemExit(f"tbtl record: {error}") from None
    stop = {"now": False}

    def request_stop(*_):
        stop["now"] = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    errors: list[str] = []
    matched: set[str] = set()
    for topic in topics:
        bag.add_topic(topic, graph[topic])

        def on_message(data: bytes, topic: str = topic) -> None:
            if errors:
                return
            try:
                bag.write(topic, time.time_ns(), data)
            except BagError as error:
                errors.append(str(error))

        def on_matched(info, topic: str = topic) -> None:
            if info.current_count > 0 and topic not in matched:
                matched.add(topic)
                print(f"matched {topic}", flush=True)  # a publisher is connected: its messages will be recorded

        node.create_subscription(message_class(graph[topic]), topic, on_message, _qos_for(node, topic, 1000), raw=True,
                                 event_callbacks=SubscriptionEventCallbacks(matched=on_matched))
    print(f"recording {', '.join(topics)} to {args.output} (Ctrl-C to stop)", flush=True)
    started = time.monotonic()
    while not stop["now"] and not errors:
        rclpy.spin_once(node, timeout_sec=0.05)
        if args.duration is not None and time.monotonic() - started >= args.duration:
            break
    # Drain what is still in flight (until 0.2 s pass without a message, at most 2 s), then finalise the
    # bag (metadata.yaml, MCAP summary).
    quiet_since, drain_end = time.monotonic(), time.monotonic() + 2.0
    while time.monotonic() - quiet_since < 0.2 and time.monotonic() < drain_end and not errors:
        before = sum(bag.counts.values())
        rclpy.spin_once(node, timeout_sec=0.05)
        if sum(bag.counts.values()) != before:
            quiet_since = time.monotonic()
    try:
        bag.close()
    except BagError as error:
        errors.append(str(error))
    counts = ", ".join(f"{t}: {n}" for t, n in bag.counts.items())
    if errors:
        print(f"tbtl record: {errors[0]}", file=sys.stderr)
        return 1
    print(f"wrote {args.output} ({counts})", flush=True)
    return 0


def _is_action_topic(topic: str) -> bool:
    return "/_action/" in topic


def cmd_bag_info(args) -> int:
    try:
        info = bag_info(args.path)
    except BagError as error:
        raise SystemExit(f"tbtl bag info: {error}") from None
    print(f"Files:             {', '.join(info['files'])} in {info['path']}")
    print(f"Storage id:        {info['storage']}")
    print(f"Duration:          {info['duration_s']:.3f}s")
    print(f"Messages:          {info['messages']}")
    print("Topic information:")
    for topic, t in sorted(info["topics"].items()):
        print(f"  Topic: {topic} | Type: {t['type']} | Count: {t['count']} | Serialization Format: cdr")
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tbtl", description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    topics = sub.add_parser("topics", help="list topics and types")
    topics.add_argument("--wait", type=float, default=DISCOVERY_WAIT, help="s of discovery (default 2)")
    echo = sub.add_parser("echo", help="print messages as YAML")
    echo.add_argument("topic")
    echo.add_argument("--once", action="store_true", help="exit after the first message")
    echo.add_argument("--field", help="print only this (dotted) field, e.g. position or header.stamp")
    echo.add_argument("--timeout", type=float, default=10.0,
                      help="s to wait for the topic to appear and, with --once, for a message (default 10)")
    hz = sub.add_parser("hz", help="print the receive rate")
    hz.add_argument("topic")
    hz.add_argument("--window", type=int, default=1000, help="messages in the statistics window")
    hz.add_argument("--duration", type=float, help="s to measure, then exit")
    hz.add_argument("--wait", type=float, default=10.0, help="s to wait for the topic to appear (default 10)")
    record = sub.add_parser("record", help="record topics to a rosbag2 MCAP bag")
    record.add_argument("topics", nargs="*", help="topics (default: every /tbtl topic except action internals)")
    record.add_argument("-o", "--output", required=True, help="bag folder to create")
    record.add_argument("--duration", type=float, help="s to record, then stop (default: until Ctrl-C/SIGTERM)")
    record.add_argument("--wait", type=float, default=DISCOVERY_WAIT, help="s of discovery (default 2)")
    bag = sub.add_parser("bag", help="bag tools")
    bag_sub = bag.add_subparsers(dest="bag_command", required=True)
    info = bag_sub.add_parser("info", help="summarise a bag")
    info.add_argument("path")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.command == "bag":
        return cmd_bag_info(args)
    rclpy.init()
    node = Node(f"tbtl_cli_{os.getpid()}", start_parameter_services=False)
    try:
        return {"topics": cmd_topics, "echo": cmd_echo, "hz": cmd_hz, "record": cmd_record}[args.command](node, args)
    except KeyboardInterrupt:
        return 0
    except ValueError as error:
        print(f"tbtl: {error}", file=sys.stderr)
        return 2
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
