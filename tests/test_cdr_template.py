"""archie_interfaces.cdr_template: the per-tick messages serialized into templates decode to
exactly the messages rclpy would build and serialize (every kind the nodes publish that way)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_typestore

from archie_interfaces import cdr_template as cdr
from archie_description.model import load_model

NAMES = list(load_model().joint_names)


STORE = get_typestore(Stores.ROS2_JAZZY)


def _typename(msg_type) -> str:
    pkg, kind = msg_type.__module__.split(".")[:2]
    return f"{pkg}/{kind}/{msg_type.__name__}"


def _decode(tpl, msg_type, stamp_ns, values=()):
    """rclpy's decoding of the template's bytes; rosbags (the bag readers) must decode them too."""
    data = tpl.encode(stamp_ns, list(values))
    STORE.deserialize_cdr(data, _typename(msg_type))  # raises on a size mismatch
    return deserialize_message(data, msg_type)


def test_joint_state_round_trip_and_reuse():
    from sensor_msgs.msg import JointState
    tpl = cdr.joint_state_template(NAMES)
    rng = np.random.default_rng(3)
    for stamp_ns in (0, 5_000_000, 12_345_678_901, 2**31 * 1_000_000_000 - 1):
        v = rng.normal(size=30)
        msg = _decode(tpl, JointState, stamp_ns, v)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == divmod(stamp_ns, 1_000_000_000)
        assert list(msg.name) == NAMES and msg.header.frame_id == ""
        assert list(msg.position) == v[:10].tolist() and list(msg.velocity) == v[10:20].tolist()
        assert list(msg.effort) == v[20:].tolist()


def test_stamped_kinds_equal_rclpy_messages():
    from geometry_msgs.msg import PointStamped, WrenchStamped
    w = _decode(cdr.wrench_stamped_template("left_sole"), WrenchStamped, 7, [1, 2, 3, 4, 5, 6])
    assert w.header.frame_id == "left_sole" and w.header.stamp.nanosec == 7
    assert [w.wrench.force.x, w.wrench.force.y, w.wrench.force.z, w.wrench.torque.x, w.wrench.torque.y,
            w.wrench.torque.z] == [1, 2, 3, 4, 5, 6]
    p = _decode(cdr.point_stamped_template("world"), PointStamped, 1_000_000_001, [-0.5, math.inf, 1e-300])
    assert p.header.frame_id == "world" and (p.header.stamp.sec, p.header.stamp.nanosec) == (1, 1)
    assert (p.point.x, p.point.y, p.point.z) == (-0.5, math.inf, 1e-300)


def test_sim_measurements_decode_to_the_expected_messages():
    """The sim's eight per-tick messages, against messages built here field by field."""
    from types import SimpleNamespace as NS

    from geometry_msgs.msg import PointStamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from scipy.spatial.transform import Rotation
    from sensor_msgs.msg import JointState

    from archie_sim.sim_messages import MeasurementMessages
    rng = np.random.default_rng(1)
    rot = Rotation.from_rotvec([0.1, 0.2, 0.3])
    m = NS(time_ns=12_345_678_901, q_rad=rng.normal(size=10), qd_rad_s=rng.normal(size=10),
           tau_applied_nm=rng.normal(size=10),
           foot_wrench_contact={"left": rng.normal(size=6), "right": rng.normal(size=6)},
           foot_wrench_ankle={"left": rng.normal(size=6), "right": rng.normal(size=6)},
           zmp_in_world_m=rng.normal(size=3), pelvis_pos_in_world_m=rng.normal(size=3),
           pelvis_rot_in_world=rot.as_matrix(),
           pelvis_lin_vel_in_world_m_s=rng.normal(size=3), pelvis_ang_vel_in_world_rad_s=rng.normal(size=3))
    encoded = MeasurementMessages(NAMES).encode(m)
    assert tuple(encoded) == MeasurementMessages.TOPICS and next(iter(encoded)) == "/clock"

    def stamped(msg, frame_id):
        msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345_678_901
        msg.header.frame_id = frame_id
        return msg

    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 12, 345_678_901
    expected = {"/clock": clock,
                "/joint_states": stamped(JointState(name=NAMES, position=m.q_rad.tolist(), velocity=m.qd_rad_s.tolist(),
                                                    effort=m.tau_applied_nm.tolist()), "")}
    for leg in ("left", "right"):
        for kind, w in (("foot", m.foot_wrench_contact[leg]), ("ankle", m.foot_wrench_ankle[leg])):
            msg = stamped(WrenchStamped(), f"{leg}_sole")
            f, t = msg.wrench.force, msg.wrench.torque
            f.x, f.y, f.z, t.x, t.y, t.z = w.tolist()
            expected[f"/sim/{leg}_{kind}_wrench"] = msg
    zmp = stamped(PointStamped(), "world")
    zmp.point.x, zmp.point.y, zmp.point.z = m.zmp_in_world_m.tolist()
    expected["/sim/zmp"] = zmp
    odo = stamped(Odometry(), "world")
    odo.child_frame_id = "pelvis"
    p, o = odo.pose.pose.position, odo.pose.pose.orientation
    p.x, p.y, p.z = m.pelvis_pos_in_world_m.tolist()
    o.x, o.y, o.z, o.w = rot.as_quat().tolist()  # scipy: x, y, z, w
    lin, ang = odo.twist.twist.linear, odo.twist.twist.angular  # child frame: pelvis axes
    lin.x, lin.y, lin.z = (rot.inv().apply(m.pelvis_lin_vel_in_world_m_s)).tolist()
    ang.x, ang.y, ang.z = (rot.inv().apply(m.pelvis_ang_vel_in_world_rad_s)).tolist()
    expected["/sim/pelvis_odometry"] = odo
    assert set(encoded) == set(expected)
    for topic, msg in expected.items():
        got = deserialize_message(encoded[topic], type(msg))
        STORE.deserialize_cdr(encoded[topic], _typename(type(msg)))
        if topic == "/sim/pelvis_odometry":  # the quaternion's sign is free; compare the rotation
            q_got = [got.pose.pose.orientation.x, got.pose.pose.orientation.y, got.pose.pose.orientation.z,
                     got.pose.pose.orientation.w]
            assert abs(abs(np.dot(q_got, rot.as_quat())) - 1.0) < 1e-12
            got.pose.pose.orientation = msg.pose.pose.orientation
            np.testing.assert_allclose([got.twist.twist.linear.x, got.twist.twist.linear.y, got.twist.twist.linear.z,
                                        got.twist.twist.angular.x, got.twist.twist.angular.y, got.twist.twist.angular.z],
                                       [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z], rtol=0, atol=1e-12)
            got.twist = msg.twist
        assert got == msg, topic


def test_gait_templates():
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header
    from trajectory_msgs.msg import JointTrajectory

    from archie_gait.gait_node import _reference_templates
    t = _reference_templates(NAMES)
    v = np.arange(30, dtype=float) / 7
    traj = _decode(t["trajectory"], JointTrajectory, 42, v)
    assert list(traj.joint_names) == NAMES and len(traj.points) == 1
    pt = traj.points[0]
    assert (list(pt.positions), list(pt.velocities), list(pt.accelerations)) == (v[:10].tolist(), v[10:20].tolist(),
                                                                                v[20:].tolist())
    assert len(pt.effort) == 0 and (pt.time_from_start.sec, pt.time_from_start.nanosec) == (0, 0)
    js = _decode(t["joint_reference"], JointState, 42, v[:20])
    assert list(js.position) == v[:10].tolist() and list(js.velocity) == v[10:20].tolist() and len(js.effort) == 0
    for phase, tpl in t["phase"].items():
        h = _decode(tpl, Header, 3_000_000_004)
        assert (h.frame_id, h.stamp.sec, h.stamp.nanosec) == (phase, 3, 4)
    pose = _decode(t["pelvis"], PoseStamped, 9, [0.1, -0.2, 0.7])
    assert pose.header.frame_id == "world"
    assert (pose.pose.position.x, pose.pose.position.y, pose.pose.position.z) == (0.1, -0.2, 0.7)
    assert (pose.pose.orientation.x, pose.pose.orientation.y, pose.pose.orientation.z, pose.pose.orientation.w) == (0, 0, 0, 1)


def test_torque_templates():
    from archie_dynamics.torque_node import _output_templates
    assert set(_output_templates(NAMES)) == {"command", "zmp", "left", "right"}


def test_wrong_value_count_is_refused():
    tpl = cdr.point_stamped_template("world")
    with pytest.raises(ValueError, match="3 float values expected, got 2"):
        tpl.encode(0, [1.0, 2.0])


def test_unlocatable_field_is_refused():
    from geometry_msgs.msg import PointStamped
    with pytest.raises(AttributeError):
        cdr.CdrTemplate(PointStamped(), ["point.w"])


def test_byte_fields_and_nested_strings():
    """A DiagnosticArray (IDL `byte` level, nested string arrays) serializes and decodes."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    status = DiagnosticStatus(level=DiagnosticStatus.WARN, name="n", hardware_id="archie", message="m",
                              values=[KeyValue(key="k", value="v"), KeyValue(key="k2", value="v2")])
    msg = _decode(cdr.CdrTemplate(DiagnosticArray(status=[status]), []), DiagnosticArray, 42)
    assert msg.header.stamp.nanosec == 42 and msg.status[0].level == DiagnosticStatus.WARN
    assert [(v.key, v.value) for v in msg.status[0].values] == [("k", "v"), ("k2", "v2")]
