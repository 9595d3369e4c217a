"""recorder_node over DDS: SIGINT closes the bag complete; both readers see every message.

A test publisher (own rclpy context, test domain) sends numbered messages on several topics
with reliable QoS; the recorder is stopped with SIGINT; the bag is read with rosbags and with
the independent `mcap` reader.
"""
from __future__ import annotations

import json
import re
import threading
import time
from pathlib import Path

import pytest
import yaml
from rosbags.highlevel import AnyReader

from ros_helpers import NodeProcess, VENV_BIN, next_domain_id, ros_env, wait_for

TOPICS = ["/joint_states", "/sim/zmp", "/test/header:std_msgs/msg/Header", "/robot_description", "/clock"]
SEQ_TOPICS = ["/joint_states", "/sim/zmp", "/test/header"]


class NumberedPublisher:
    """Numbered messages (header.frame_id = sequence number) from an in-process node."""

    def __init__(self, domain_id: int, monkeypatch):
        import rclpy
        from rclpy.context import Context
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from geometry_msgs.msg import PointStamped
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Header, String

        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("recorder_test_publisher", context=self.context)
        stream = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.types = {"/joint_states": JointState, "/sim/zmp": PointStamped, "/test/header": Header}
        self.pubs = {t: self.node.create_publisher(c, t, stream) for t, c in self.types.items()}
        self.clock_pub = self.node.create_publisher(Clock, "/clock", QoSProfile(depth=10))
        self.description_pub = self.node.create_publisher(String, "/robot_description", latched)
        self.String, self.Clock = String, Clock
        self.sent = {t: 0 for t in SEQ_TOPICS}

    def wait_matched(self, timeout=30.0, clock_subscribers=1):
        everything = list(self.pubs.values()) + [self.description_pub]
        wait_for(lambda: all(p.get_subscription_count() > 0 for p in everything)
                 and self.clock_pub.get_subscription_count() >= clock_subscribers, timeout,
                 "the recorder's subscriptions to match")

    def publish_clock(self, sec: int):
        from builtin_interfaces.msg import Time
        self.clock_pub.publish(self.Clock(clock=Time(sec=sec)))

    def publish_description(self):
        self.description_pub.publish(self.String(data="<robot name='archie'/>"))

    def publish_one(self, topic: str):
        i = self.sent[topic]
        msg = self.types[topic]()
        header = msg if topic == "/test/header" else msg.header
        header.frame_id = str(i)
        header.stamp.sec = i
        if topic == "/joint_states":
            msg.name = [f"j{k}" for k in range(10)]
            msg.position = [0.001 * i + k for k in range(10)]
            msg.velocity = [0.0] * 10
            msg.effort = [float(k) for k in range(10)]
        elif topic == "/sim/zmp":
            msg.point.x = 0.001 * i
        self.pubs[topic].publish(msg)
        self.sent[topic] = i + 1

    def all_acked(self, timeout_s=10.0):
        from rclpy.duration import Duration
        return all(p.wait_for_all_acked(Duration(seconds=timeout_s)) for p in self.pubs.values())

    def close(self):
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def domain():
    return next_domain_id()


@pytest.fixture
def publisher(domain, monkeypatch):
    pub = NumberedPublisher(domain, monkeypatch)
    yield pub
    pub.close()


def start_recorder(bag: Path, domain: int, tmp_path: Path, *extra: str) -> NodeProcess:
    topics = "[" + ",".join(f"'{t}'" for t in TOPICS) + "]"
    args = ["--ros-args", "-p", f"output_dir:={bag}", "-p", f"topics:={topics}", *extra]
    return NodeProcess("recorder_node", args, env=ros_env(domain), log_dir=tmp_path)


def read_rosbags(bag: Path) -> dict[str, list]:
    """topic -> [(timestamp_ns, raw bytes, message)] read with rosbags."""
    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, bytes(raw), reader.deserialize(raw, conn.msgtype)))
    return out


def read_mcap(bag: Path) -> dict[str, list[bytes]]:
    """topic -> [raw bytes] read with the independent mcap reader (its own index)."""
    from mcap.reader import make_reader
    files = list(bag.glob("*.mcap"))
    assert len(files) == 1, files
    out: dict[str, list[bytes]] = {}
    with open(files[0], "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, "mcap file has no summary section (not closed)"
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            assert channel.message_encoding == "cdr" and schema.encoding == "ros2msg"
            out.setdefault(channel.topic, []).append(bytes(message.data))
    return out


def jazzy_hash(msgtype: str) -> str:
    """RIHS01 type hash from the Jazzy install's own type description JSON (independent of rosbags)."""
    pkg, _, name = msgtype.split("/")
    doc = json.loads((VENV_BIN.parent / "share" / pkg / "msg" / f"{name}.json").read_text())
    return next(h["hash_string"] for h in doc["type_hashes"] if h["type_name"] == msgtype)


def seqs(entries) -> list[int]:
    return [int((m if not hasattr(m, "header") else m.header).frame_id) for _, _, m in entries]


@pytest.mark.slow
@pytest.mark.timeout(120)
@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_sigint_after_delivery_keeps_exact_counts(tmp_path, domain, publisher, storage):
    bag = tmp_path / "bag"
    n = 400
    rec = start_recorder(bag, domain, tmp_path, "-p", f"storage:={storage}", "-p", "use_sim_time:=true")
    with rec:
        publisher.publish_description()
        publisher.wait_matched(clock_subscribers=2)   # the raw /clock subscription and the time source
        for _ in range(5):                    # sim time 100 s: every receive stamp must be 100 s
            publisher.publish_clock(100)
            time.sleep(0.2)
        for _ in range(n):
            for topic in SEQ_TOPICS:
                publisher.publish_one(topic)
        assert publisher.all_acked(), "the recorder did not acknowledge every message"
        code = rec.stop()
    log = rec.log_path.read_text(errors="replace")
    assert code == 0, log
    assert "Traceback" not in log, log

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == storage
    assert isinstance(meta["custom_data"], dict) and meta["custom_data"]     # rosbag2 decodes a map
    by_topic = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    for topic in SEQ_TOPICS:
        assert by_topic[topic]["message_count"] == n
        tm = by_topic[topic]["topic_metadata"]
        assert tm["type_description_hash"] == jazzy_hash(tm["type"])
        assert tm["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert by_topic["/robot_description"]["topic_metadata"]["offered_qos_profiles"][0]["durability"] \
        == "transient_local"
    assert by_topic["/robot_description"]["message_count"] == 1

    got = read_rosbags(bag)
    for topic in SEQ_TOPICS:
        assert seqs(got[topic]) == list(range(n)), topic
        stamps = {t for t, _, _ in got[topic]}
        assert stamps == {100 * 10**9}, f"{topic}: receive times {sorted(stamps)[:3]} are not sim time"
    first_js = got["/joint_states"][7][2]
    assert list(first_js.position) == pytest.approx([0.007 + k for k in range(10)])
    assert got["/robot_description"][0][2].data == "<robot name='archie'/>"
    assert len(got["/clock"]) == 5 and {c.clock.sec for _, _, c in got["/clock"]} == {100}
    m = re.search(r"closed bag .*: (\d+) messages", log)
    assert m and int(m.group(1)) == 3 * n + 1 + 5, log

    if storage == "mcap":
        raw = read_mcap(bag)
        assert sorted(raw) == sorted(got)
        for topic in got:
            assert raw[topic] == [r for _, r, _ in got[topic]], topic


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_sigint_mid_stream_leaves_readable_complete_prefix(tmp_path, domain, publisher):
    bag = tmp_path / "bag"
    rec = start_recorder(bag, domain, tmp_path)
    stop = threading.Event()

    def stream():
        while not stop.is_set():
            for topic in SEQ_TOPICS:
                publisher.publish_one(topic)
            time.sleep(0.001)

    with rec:
        publisher.publish_description()
        publisher.wait_matched()
        worker = threading.Thread(target=stream, daemon=True)
        worker.start()
        try:
            wait_for(lambda: publisher.sent["/sim/zmp"] > 800, 30, "800 messages sent")
            code = rec.stop()                 # SIGINT while the publisher keeps sending
        finally:
            stop.set()
            worker.join(5)
    log = rec.log_path.read_text(errors="replace")
    assert code == 0, log
    assert "Traceback" not in log, log
    got = read_rosbags(bag)
    raw = read_mcap(bag)
    m = re.search(r"closed bag [^:]*: \d+ messages \((.*)\)", log)
    assert m, log
    logged = {k: int(v) for k, v in (kv.rsplit(": ", 1) for kv in m.group(1).split(", "))}
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    meta_counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    for topic in SEQ_TOPICS:
        k = len(got[topic])
        assert k > 200, f"{topic}: only {k} messages recorded"
        # reliable delivery: what was received is a gap-free run of the publisher's sequence
        # (it may start after 0: the publisher can see the match before the recorder's side has
        # matched, and volatile samples sent in between are not for it; exact counts from 0 are
        # checked in test_sigint_after_delivery_keeps_exact_counts)
        s = seqs(got[topic])
        assert s == list(range(s[0], s[0] + k)), topic
        assert k <= publisher.sent[topic]
        assert len(raw[topic]) == k == logged[topic] == meta_counts[topic], topic
    assert len(got["/robot_description"]) == 1


@pytest.mark.timeout(60)
@pytest.mark.parametrize("extra, needle", [
    (["-p", "storage:=rosbag1"], "parameter storage"),
    (["-p", "topics:=['/no/such/topic']"], "/no/such/topic"),
    (["-p", "drain_timeout_s:=-1.0"], "drain_timeout_s"),
])
def test_bad_parameters_refuse_to_start(tmp_path, domain, extra, needle):
    bag = tmp_path / "bag"
    with NodeProcess("recorder_node", ["--ros-args", "-p", f"output_dir:={bag}", *extra],
                     env=ros_env(domain), log_dir=tmp_path) as proc:
        proc.proc.wait(30)
    assert proc.proc.returncode != 0
    assert needle in proc.log_path.read_text() and "refusing to start" in proc.log_path.read_text()
    assert "Traceback" not in proc.log_path.read_text()


@pytest.mark.timeout(60)
def test_existing_bag_path_refused(tmp_path, domain):
    bag = tmp_path / "bag"
    bag.mkdir()
    with NodeProcess("recorder_node", ["--ros-args", "-p", f"output_dir:={bag}"],
                     env=ros_env(domain), log_dir=tmp_path) as proc:
        proc.proc.wait(30)
    assert proc.proc.returncode != 0
    assert "exists already" in proc.log_path.read_text()
