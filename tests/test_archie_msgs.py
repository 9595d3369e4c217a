"""archie_msgs/GaitReference (and the vendored tf2_msgs/TFMessage where no wheel has it) as a
real ROS 2 type in the venv (scripts/build_interfaces.sh): it crosses DDS between two processes
with every field intact, the RIHS01 type hash advertised over DDS equals the one rosbags
computes from the .msg text (tf2_msgs: from rosbags' built-in Jazzy typestore), and a bag of
rclpy-serialised messages written with rosbags (mcap) reads back with that hash."""
from __future__ import annotations

import array
import dataclasses
import sys
import time
from pathlib import Path

import pytest
import yaml

from ros_helpers import NodeProcess, next_domain_id, ros_env

pytestmark = pytest.mark.timeout(60)

ROOT = Path(__file__).resolve().parents[1]
MSG_FILE = ROOT / "ros2_ws" / "src" / "archie_msgs" / "msg" / "GaitReference.msg"
GAIT_TYPE = "archie_msgs/msg/GaitReference"
TF_TYPE = "tf2_msgs/msg/TFMessage"
GAIT_TOPIC = "/test_archie_msgs/gait_reference"
TF_TOPIC = "/test_archie_msgs/tf"

try:
    from archie_msgs.msg import GaitReference
    from tf2_msgs.msg import TFMessage
except ImportError as e:  # pragma: no cover - a setup problem, said plainly
    raise ImportError(f"{e}: build the interface packages into the venv with "
                      "`bash scripts/build_interfaces.sh` (scripts/setup_venv.sh runs it)") from e

# The sample messages, built the same way in this process and in the publisher process.
BUILD = r'''
from archie_msgs.msg import GaitReference
from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage

JOINTS = ["l_hip_yaw", "l_hip_roll", "l_hip_pitch", "l_knee", "l_ankle_pitch", "l_ankle_roll",
          "r_hip_yaw", "r_hip_roll", "r_hip_pitch", "r_knee", "r_ankle_pitch", "r_ankle_roll"]


def gait_reference(k):
    m = GaitReference()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 5_000_000, 1_000_000_000)
    m.header.frame_id = "world"
    m.support_phase = (GaitReference.PHASE_DOUBLE_SUPPORT, GaitReference.PHASE_LEFT_STANCE,
                       GaitReference.PHASE_RIGHT_STANCE)[k % 3]
    n = len(JOINTS)
    m.joint_names = JOINTS
    m.position = [0.01 * k + 0.1 * i for i in range(n)]
    m.velocity = [-0.5 * i - k for i in range(n)]
    m.acceleration = [1e-3 * i * i + 2.0 * k for i in range(n)]
    p = m.pelvis_pose
    p.position.x, p.position.y, p.position.z = 0.002 * k, -0.01, 0.31
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = 0.0, 0.0, 0.0499792, 0.9987503
    m.pelvis_twist.linear.x, m.pelvis_twist.angular.z = 0.2, 0.05 * k
    m.pelvis_accel.linear.y, m.pelvis_accel.angular.x = -0.3 * k, 0.25
    m.com.x, m.com.y, m.com.z = 0.002 * k + 0.01, -0.02, 0.29
    m.zmp.x, m.zmp.y, m.zmp.z = 0.002 * k + 0.03, -0.04, 0.0
    return m


def tf_message(k):
    out = TFMessage()
    for i, child in enumerate(("pelvis", "l_foot", "r_foot")):
        t = TransformStamped()
        t.header.stamp.sec = k
        t.header.frame_id = "world"
        t.child_frame_id = child
        t.transform.translation.x, t.transform.translation.z = 0.1 * i + k, 0.3 - 0.1 * i
        t.transform.rotation.w = 1.0
        out.transforms.append(t)
    return out
'''
_ns: dict = {}
exec(BUILD, _ns)
gait_reference, tf_message = _ns["gait_reference"], _ns["tf_message"]

PUBLISHER = BUILD + f'''
import rclpy
from rclpy.executors import ExternalShutdownException

rclpy.init()
node = rclpy.create_node("archie_msgs_test_publisher")
gait_pub = node.create_publisher(GaitReference, {GAIT_TOPIC!r}, 10)
tf_pub = node.create_publisher(TFMessage, {TF_TOPIC!r}, 10)
k = 0


def tick():
    global k
    gait_pub.publish(gait_reference(k))
    tf_pub.publish(tf_message(k))
    k += 1


node.create_timer(0.05, tick)
print("publishing", flush=True)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
'''


def plain(value):
    """A message (rclpy or rosbags) as nested dicts/lists, for field-by-field comparison."""
    if hasattr(value, "get_fields_and_field_types"):
        return {f: plain(getattr(value, f)) for f in value.get_fields_and_field_types()}
    if dataclasses.is_dataclass(value):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.name.startswith("__") and not f.name.isupper()}  # rosbags: __msgtype__, constants
    if isinstance(value, (list, tuple, array.array)) or type(value).__name__ == "ndarray":
        return [plain(v) for v in value]
    if hasattr(value, "item"):  # numpy scalar
        return value.item()
    return value


def rosbags_typestore():
    """The rosbags Jazzy typestore plus GaitReference registered from its .msg text."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(MSG_FILE.read_text(), GAIT_TYPE))
    return store


@pytest.fixture(scope="module")
def dds(tmp_path_factory):
    """A publisher process (GaitReference + TFMessage at 20 Hz) and an in-process test node."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    domain = next_domain_id()
    env = ros_env(domain)
    log_dir = tmp_path_factory.mktemp("archie_msgs_pub")
    script = log_dir / "publisher.py"
    script.write_text(PUBLISHER)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        mp.setenv("ROS_DOMAIN_ID", str(domain))
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain)
    pub = NodeProcess(Path(sys.executable).name, [str(script)], env=env, log_dir=log_dir)
    try:
        node = rclpy.create_node("archie_msgs_test_listener", context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        received = {GAIT_TOPIC: [], TF_TOPIC: []}
        node.create_subscription(GaitReference, GAIT_TOPIC, received[GAIT_TOPIC].append, 10)
        node.create_subscription(TFMessage, TF_TOPIC, received[TF_TOPIC].append, 10)

        def spin_until(predicate, timeout, what):
            deadline = time.monotonic() + timeout
            while not predicate():
                assert pub.proc.poll() is None, f"publisher exited\n{pub.log()}"
                assert time.monotonic() < deadline, f"timed out after {timeout} s waiting for {what}\n{pub.log()}"
                executor.spin_once(timeout_sec=0.05)

        spin_until(lambda: all(len(v) >= 2 for v in received.values()), 20.0, "messages from the publisher")
        yield node, received, spin_until
    finally:
        pub.stop()
        rclpy.shutdown(context=ctx)


def test_gait_reference_round_trips_over_dds(dds):
    _node, received, _spin = dds
    msgs = received[GAIT_TOPIC]
    for m in msgs:
        k = round(m.header.stamp.sec * 200 + m.header.stamp.nanosec / 5_000_000)
        assert plain(m) == plain(gait_reference(k)), k
    assert len(msgs[0].position) == 12 and msgs[0].joint_names[3] == "l_knee"
    assert GaitReference.PHASE_DOUBLE_SUPPORT == 0 and GaitReference.PHASE_LEFT_STANCE == 1
    assert GaitReference.PHASE_RIGHT_STANCE == 2
    tfs = received[TF_TOPIC]
    assert plain(tfs[0]) == plain(tf_message(tfs[0].transforms[0].header.stamp.sec))


def advertised_hash(node, topic: str) -> str:
    infos = [i for i in node.get_publishers_info_by_topic(topic) if i.node_name == "archie_msgs_test_publisher"]
    assert len(infos) == 1, infos
    return str(infos[0].topic_type_hash)


def test_advertised_type_hash_equals_rosbags(dds):
    node, _received, _spin = dds
    expected = rosbags_typestore().hash_rihs01(GAIT_TYPE)
    assert expected.startswith("RIHS01_")
    assert advertised_hash(node, GAIT_TOPIC) == expected


def test_tf_message_hash_equals_upstream(dds):
    """tf2_msgs (wheel, distro or the vendored copy) advertises upstream Jazzy's type hash."""
    from rosbags.typesys import Stores, get_typestore
    node, _received, _spin = dds
    assert advertised_hash(node, TF_TOPIC) == get_typestore(Stores.ROS2_JAZZY).hash_rihs01(TF_TYPE)


def write_bag(path: Path, topic: str, msgtype: str, store, messages) -> None:
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin, Writer
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(topic, msgtype, typestore=store)
        for k, msg in enumerate(messages):
            writer.write(conn, 1_000_000_000 + k * 5_000_000, serialize_message(msg))


def check_bag(path: Path, topic: str, msgtype: str, expected_hash: str, messages, definition_line: str):
    """metadata.yaml, the mcap schema and every message of the bag written by write_bag."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap"
    (topic_info,) = meta["topics_with_message_count"]
    assert topic_info["topic_metadata"]["name"] == topic
    assert topic_info["topic_metadata"]["type"] == msgtype
    assert topic_info["topic_metadata"]["type_description_hash"] == expected_hash
    assert topic_info["message_count"] == len(messages)

    (mcap_file,) = path.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        summary = make_reader(f).get_summary()
    (schema,) = summary.schemas.values()
    assert schema.name == msgtype and schema.encoding == "ros2msg"
    assert definition_line in schema.data.decode()

    with Reader(path) as reader:
        (conn,) = reader.connections
        assert conn.digest == expected_hash and conn.msgtype == msgtype
        raws = [raw for _c, _t, raw in reader.messages()]
    # A reader that knows nothing but the bag rebuilds the type and its hash from the schema.
    with AnyReader([path]) as reader:
        assert reader.typestore.hash_rihs01(msgtype) == expected_hash
        decoded = [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages()]
    assert len(raws) == len(decoded) == len(messages)
    cls = type(messages[0])
    for raw, dec, msg in zip(raws, decoded, messages):
        assert plain(dec) == plain(msg)
        assert plain(deserialize_message(raw, cls)) == plain(msg)


def test_gait_reference_bag_round_trip(tmp_path):
    store = rosbags_typestore()
    messages = [gait_reference(k) for k in range(20)]
    bag = tmp_path / "gait_bag"
    write_bag(bag, "/gait/reference", GAIT_TYPE, store, messages)
    check_bag(bag, "/gait/reference", GAIT_TYPE, store.hash_rihs01(GAIT_TYPE), messages,
              "geometry_msgs/Accel pelvis_accel")


def test_tf_message_bag_round_trip(tmp_path):
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    messages = [tf_message(k) for k in range(10)]
    bag = tmp_path / "tf_bag"
    write_bag(bag, "/tf", TF_TYPE, store, messages)
    check_bag(bag, "/tf", TF_TYPE, store.hash_rihs01(TF_TYPE), messages,
              "geometry_msgs/TransformStamped[] transforms")
