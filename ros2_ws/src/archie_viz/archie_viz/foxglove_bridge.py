"""`archie_foxglove_bridge`: a live view of the suite for Foxglove (desktop or web).

A WebSocket server (the foxglove-sdk package; 127.0.0.1 by default, `port` parameter) with one
channel per suite topic (/tf, /tf_static and /robot_description included): its ROS 2 schema
(encoding ros2msg, the full message definition with dependencies, as in the bags) and the CDR
bytes as received (raw subscriptions: nothing is deserialised). Latched topics
(/robot_description, /tf_static) are sent again to a client that subscribes later.
Open Foxglove, "Open connection" -> Foxglove WebSocket -> ws://127.0.0.1:8765; the layout
docs/foxglove_layout.json shows the 3D view, joint plots and the ZMP.
"""
from __future__ import annotations

import sys
import threading
import time

from rclpy.node import Node

from archie_interfaces import topics
from archie_interfaces.parameters import Param, declare
from archie_interfaces.ros_common import lean_subscription, spin_node

SPEC = (
    Param("host", "127.0.0.1", "address the WebSocket server binds to (0.0.0.0: every interface)"),
    Param("port", 8765, "WebSocket port (0: any free port, printed at start)", bounds=(0, 65535)),
    Param("topics", list(topics.SUITE_TOPICS), "topics to forward: '/name' (suite topic) or '/name:pkg/msg/Type'",
          length=(1, None)),
)


def ros2msg_schema(msgtype: str) -> bytes:
    """The message definition text of a type (ros2msg: the type and its dependencies)."""
    from archie_bags.writer import jazzy_typestore
    text, _ = jazzy_typestore().generate_msgdef(msgtype, ros_version=2)
    return text.encode()


class FoxgloveBridge(Node):
    def __init__(self):
        super().__init__("archie_foxglove_bridge")
        import foxglove
        from foxglove.websocket import ServerListener
        self.p = declare(self, SPEC)
        self.lock = threading.Lock()
        self.latched: dict[str, bytes] = {}   # last message of each transient-local topic
        self.resend: set[str] = set()
        self.forwarded = 0
        bridge = self

        class Listener(ServerListener):  # the SDK's no-op callbacks for the rest (unsubscribe, ...)
            def on_subscribe(self, client, channel):
                with bridge.lock:
                    bridge.resend.add(channel.topic)

        self.channels = {}
        for spec in self.p["topics"]:
            name, msgtype = topics.parse_topic_spec(spec)
            qos = topics.topic_qos(name)
            self.channels[name] = foxglove.Channel(
                name, message_encoding="cdr",
                schema=foxglove.Schema(name=msgtype, encoding="ros2msg", data=ros2msg_schema(msgtype)))
            latched = qos.durability == "transient_local"
            lean_subscription(self, topics.message_class(msgtype), name,
                              (lambda raw, n=name, lt=latched: self._forward(n, raw, lt)), qos.to_rclpy(), raw=True)
        # the server starts once every channel exists: a client connecting earlier saw a partial set
        # and could subscribe to a channel id the server did not know yet
        self.server = foxglove.start_server(name="archie", host=self.p["host"], port=self.p["port"],
                                            server_listener=Listener(), supported_encodings=["cdr"])
        self.port = self.server.port
        self.create_timer(0.2, self._resend_latched)
        self.get_logger().info(f"Foxglove WebSocket server on ws://{self.p['host']}:{self.port}: "
                               f"{len(self.channels)} topics")

    def _forward(self, name: str, raw: bytes, latched: bool) -> None:
        if latched:
            with self.lock:
                self.latched[name] = bytes(raw)
        self.channels[name].log(bytes(raw), log_time=time.time_ns())
        self.forwarded += 1

    def _resend_latched(self) -> None:
        with self.lock:
            due = [(t, self.latched[t]) for t in self.resend if t in self.latched]
            self.resend -= {t for t, _ in due}
        for name, raw in due:
            self.channels[name].log(raw, log_time=time.time_ns())

    def on_shutdown(self) -> None:
        self.server.stop()


def main(argv=None) -> int:
    return spin_node(FoxgloveBridge, args=argv)


if __name__ == "__main__":
    sys.exit(main())
