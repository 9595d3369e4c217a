"""`archie_topic`: inspect live topics without the ros2 CLI (on a ROS 2 install use
`ros2 topic`), on rclpy's graph API. Any installed message type decodes (the suite's, the
standard ones, archie_msgs).

    archie_topic list [-t]                 topics and their types
    archie_topic echo TOPIC [-n N]         print messages (YAML-like), N then exit
    archie_topic hz TOPIC [--window S]     message rate over each window of S wall seconds
    archie_topic info TOPIC [-v]           type, publisher and subscriber counts; -v: nodes and QoS

Options go before `--ros-args`; the domain is ROS_DOMAIN_ID as usual. Exit 0, 1 if the topic
was not found (or nothing arrived before --timeout), 2 on a bad command line.
"""
from __future__ import annotations

import argparse
import sys
import time

from archie_interfaces import topics


def to_yaml(msg, indent: int = 0) -> str:
    """A message as YAML-like text (like `ros2 topic echo`); arrays of numbers on one line."""
    pad = "  " * indent
    lines = []
    for field in msg.get_fields_and_field_types():
        value = getattr(msg, field)
        if hasattr(value, "get_fields_and_field_types"):
            lines.append(f"{pad}{field}:")
            lines.append(to_yaml(value, indent + 1))
        elif isinstance(value, (list, tuple)) or type(value).__name__ == "ndarray" or hasattr(value, "tolist"):
            items = list(value.tolist() if hasattr(value, "tolist") else value)
            if items and hasattr(items[0], "get_fields_and_field_types"):
                lines.append(f"{pad}{field}:")
                for item in items:
                    sub = to_yaml(item, indent + 2).splitlines()
                    lines.append(f"{pad}- {sub[0].strip()}")
                    lines.extend(f"{pad}  {s[len(pad) + 2:] if s.startswith(pad + '  ') else s}" for s in sub[1:])
            else:
                lines.append(f"{pad}{field}: [{', '.join(repr(v) if isinstance(v, str) else str(v) for v in items)}]")
        elif isinstance(value, str):
            lines.append(f"{pad}{field}: {value!r}" if "\n" not in value else f"{pad}{field}: |\n" + "\n".join(
                f"{pad}  {ln}" for ln in value.splitlines()))
        else:
            lines.append(f"{pad}{field}: {value}")
    return "\n".join(lines)


def _qos_text(q) -> str:
    return (f"reliability {q.reliability.name.lower()}, durability {q.durability.name.lower()}, "
            f"history {q.history.name.lower()}, depth {q.depth}")


def _topic_type(node, name: str, timeout_s: float) -> str | None:
    """The topic's type from the graph (waiting for discovery up to timeout_s), else the contract's."""
    import rclpy
    deadline = time.monotonic() + timeout_s
    while True:
        found = dict(node.get_topic_names_and_types())
        if name in found and found[name]:
            return found[name][0]
        if time.monotonic() > deadline:
            return topics.SUITE_TOPICS.get(name)
        rclpy.spin_once(node, timeout_sec=0.05)


def _reader_qos(node, name: str):
    """A QoS that matches the publishers (like ros2 topic echo): reliable and transient local
    only if every publisher offers it."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    pubs = node.get_publishers_info_by_topic(name)
    reliable = bool(pubs) and all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs)
    latched = bool(pubs) and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
    if not pubs and name in topics.BY_NAME:
        return topics.BY_NAME[name].qos.with_depth(100).to_rclpy()
    return QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def cmd_list(node, a) -> int:
    import rclpy
    end = time.monotonic() + a.discovery
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    for name, types in sorted(node.get_topic_names_and_types()):
        print(f"{name} [{', '.join(types)}]" if a.show_types else name)
    return 0


def cmd_info(node, a) -> int:
    import rclpy
    end = time.monotonic() + a.discovery  # the whole discovery time: every endpoint and its node's name
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    msgtype = _topic_type(node, a.topic, 0.0)
    pubs, subs = node.get_publishers_info_by_topic(a.topic), node.get_subscriptions_info_by_topic(a.topic)
    if msgtype is None:
        print(f"archie_topic: unknown topic {a.topic}", file=sys.stderr)
        return 1
    print(f"Type: {msgtype}\nPublisher count: {len(pubs)}\nSubscription count: {len(subs)}")
    if a.verbose:
        for kind, infos in (("Publisher", pubs), ("Subscription", subs)):
            for i in infos:
                ns = i.node_namespace.rstrip("/")
                print(f"\n{kind}: node {ns}/{i.node_name}\n  type: {i.topic_type}\n  QoS: {_qos_text(i.qos_profile)}")
    return 0


def _subscribe(node, a, callback, raw: bool):
    msgtype = _topic_type(node, a.topic, a.discovery)
    if msgtype is None:
        print(f"archie_topic: topic {a.topic} not found (no publisher discovered, not a suite topic)", file=sys.stderr)
        return None
    return node.create_subscription(topics.message_class(msgtype), a.topic, callback, _reader_qos(node, a.topic),
                                    raw=raw)


def cmd_echo(node, a) -> int:
    import rclpy
    state = {"n": 0}

    def show(msg):
        state["n"] += 1
        if not (a.count and state["n"] > a.count):
            print(to_yaml(msg) + "\n---", flush=True)
    if _subscribe(node, a, show, raw=False) is None:
        return 1
    deadline = time.monotonic() + a.timeout if a.timeout else None
    while rclpy.ok() and not (a.count and state["n"] >= a.count):
        if deadline is not None and time.monotonic() > deadline:
            break
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0 if state["n"] else 1


def cmd_hz(node, a) -> int:
    import rclpy
    arrivals: list[float] = []
    if _subscribe(node, a, lambda raw: arrivals.append(time.monotonic()), raw=True) is None:
        return 1
    t_end = time.monotonic() + a.timeout if a.timeout else None
    reported = 0
    while rclpy.ok() and (t_end is None or time.monotonic() < t_end):
        rclpy.spin_once(node, timeout_sec=0.05)
        if arrivals and time.monotonic() - arrivals[0] >= a.window * (reported + 1):
            win = [t for t in arrivals if t >= arrivals[-1] - a.window]
            if len(win) >= 2:
                rate = (len(win) - 1) / (win[-1] - win[0])
                gaps = [b - c for b, c in zip(win[1:], win[:-1])]
                print(f"average rate: {rate:.3f}\n\tmin: {min(gaps):.4f}s max: {max(gaps):.4f}s "
                      f"window: {len(win)}", flush=True)
                reported += 1
                if a.count and reported >= a.count:
                    break
    return 0 if reported else 1


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="archie_topic", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("list", help="topics and their types")
    p.add_argument("-t", "--show-types", action="store_true")
    for name, help_ in (("echo", "print messages"), ("hz", "message rate"), ("info", "publishers, subscribers, QoS")):
        q = sub.add_parser(name, help=help_)
        q.add_argument("topic")
        if name == "echo":
            q.add_argument("-n", "--count", type=int, default=0, help="exit after N messages (default 0: never)")
        if name == "hz":
            q.add_argument("--window", type=float, default=2.0, help="wall seconds per measurement (default 2)")
            q.add_argument("-n", "--count", type=int, default=0, help="exit after N reports (default 0: never)")
        if name in ("echo", "hz"):
            q.add_argument("--timeout", type=float, default=0.0, help="give up after S wall seconds (default 0: never)")
        if name == "info":
            q.add_argument("-v", "--verbose", action="store_true", help="each endpoint's node and QoS")
    for p in sub.choices.values():
        p.add_argument("--discovery", type=float, default=2.0, help="wait this long (s) for discovery (default 2)")
    return ap.parse_args(argv)


def main(argv=None) -> int:
    import rclpy
    argv = list(sys.argv if argv is None else argv)
    ros_args = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    a = parse_args(argv[1:])
    if getattr(a, "topic", "/").startswith("/") is False:
        a.topic = "/" + a.topic
    rclpy.init(args=[argv[0], *ros_args])
    node = rclpy.create_node("archie_topic", start_parameter_services=False)
    try:
        return {"list": cmd_list, "echo": cmd_echo, "hz": cmd_hz, "info": cmd_info}[a.command](node, a)
    except KeyboardInterrupt:
        return 0
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
