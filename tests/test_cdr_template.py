"""archie_interfaces.cdr_template: the per-tick messages serialized into templates decode to
exactly the messages rclpy would build and serialize (every kind the nodes publish that way)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_typestore

from archie_interfaces import cdr_template as cdr
from archie_interfaces.gait_reference import register_archie_types
from archie_description.model import load_model

NAMES = list(load_model().joint_names)


STORE = get_typestore(Stores.ROS2_JAZZY)
register_archie_types(STORE)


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
    """The sim's nine per-tick messages, against messages built here field by field."""
    from types import SimpleNamespace as NS

    from geometry_msgs.msg import PointStamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from scipy.spatial.transform import Rotation
    from sensor_msgs.msg import Imu, JointState

    from archie_sim.sim_imu import ImuReading
    from archie_sim.sim_messages import MeasurementMessages
    rng = np.random.default_rng(1)
    rot = Rotation.from_rotvec([0.1, 0.2, 0.3])
    imu = ImuReading(12_345_678_901, 12_340_000_000, rot.as_quat(), rng.normal(size=3), rng.normal(size=3),
                     *(np.diag(rng.uniform(size=3)) for _ in range(3)))
    m = NS(time_ns=12_345_678_901, q_rad=rng.normal(size=10), qd_rad_s=rng.normal(size=10),
           tau_applied_nm=rng.normal(size=10),
           foot_wrench_contact={"left": rng.normal(size=6), "right": rng.normal(size=6)},
           foot_wrench_ankle={"left": rng.normal(size=6), "right": rng.normal(size=6)},
           zmp_in_world_m=rng.normal(size=3), pelvis_pos_in_world_m=rng.normal(size=3),
           pelvis_rot_in_world=rot.as_matrix(),
           pelvis_lin_vel_in_world_m_s=rng.normal(size=3), pelvis_ang_vel_in_world_rad_s=rng.normal(size=3), imu=imu)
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
    im = stamped(Imu(), "imu_link")
    im.orientation.x, im.orientation.y, im.orientation.z, im.orientation.w = imu.orientation_xyzw.tolist()
    im.angular_velocity.x, im.angular_velocity.y, im.angular_velocity.z = imu.angular_velocity_in_imu_rad_s.tolist()
    a = im.linear_acceleration
    a.x, a.y, a.z = imu.specific_force_in_imu_m_s2.tolist()
    im.orientation_covariance = imu.orientation_covariance.ravel()
    im.angular_velocity_covariance = imu.angular_velocity_covariance.ravel()
    im.linear_acceleration_covariance = imu.specific_force_covariance.ravel()
    expected["/imu"] = im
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


def test_gait_reference_codec():
    """The gait's one per-tick message: keyword encode into the phase's template, decoded by
    rclpy and rosbags to the values given; the codec's decode reorders joints and refuses bad input."""
    from archie_msgs.msg import GaitReference

    from archie_gait.gait_node import _reference_templates
    from archie_interfaces.vocabulary import PHASES
    codec = _reference_templates(NAMES)
    v = np.arange(30, dtype=float) / 7
    kw = dict(q=v[:10], qd=v[10:20], qdd=v[20:], pelvis_xyz=[0.1, -0.2, 0.7], pelvis_vel=[0.3, 0.0, -0.01],
              pelvis_acc=[-1.5, 0.25, 0.0], com=[0.05, 0.0, 0.6], zmp=[0.04, -0.03, 0.0])
    for code, phase in enumerate(PHASES):
        data = codec.encode(3_000_000_004, phase, **kw)
        STORE.deserialize_cdr(data, "archie_msgs/msg/GaitReference")  # raises on a size mismatch
        m = deserialize_message(data, GaitReference)
        assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (3, 4, "world")
        assert m.support_phase == code and list(m.joint_names) == NAMES
        assert (list(m.position), list(m.velocity), list(m.acceleration)) == (v[:10].tolist(), v[10:20].tolist(),
                                                                              v[20:].tolist())
        p, o = m.pelvis_pose.position, m.pelvis_pose.orientation
        assert (p.x, p.y, p.z) == (0.1, -0.2, 0.7) and (o.x, o.y, o.z, o.w) == (0, 0, 0, 1)
        tw, ac = m.pelvis_twist, m.pelvis_accel
        assert (tw.linear.x, tw.linear.y, tw.linear.z) == (0.3, 0.0, -0.01) and tw.angular.z == 0.0
        assert (ac.linear.x, ac.linear.y, ac.linear.z) == (-1.5, 0.25, 0.0) and ac.angular.x == 0.0
        assert (m.com.x, m.com.y, m.com.z, m.zmp.x, m.zmp.y, m.zmp.z) == (0.05, 0.0, 0.6, 0.04, -0.03, 0.0)
        d = codec.decode(m)
        assert d.stamp_ns == 3_000_000_004 and d.phase == phase
        np.testing.assert_array_equal(d.q, v[:10])
        np.testing.assert_array_equal(d.pelvis_in_world[:3, 3], [0.1, -0.2, 0.7])
    # decode: joints in any order come back in model order; no accelerations -> None
    order = list(reversed(range(10)))
    m.joint_names = [NAMES[i] for i in order]
    m.position, m.velocity, m.acceleration = [float(v[i]) for i in order], [float(v[10 + i]) for i in order], []
    d = codec.decode(m)
    np.testing.assert_array_equal(d.q, v[:10])
    np.testing.assert_array_equal(d.qd, v[10:20])
    assert d.qdd is None
    for field, val, match in (("support_phase", 3, "unknown support_phase 3"),
                              ("position", [0.0] * 9, "9 values for 10 joint names")):
        bad = deserialize_message(codec.encode(0, "left_stance", **kw), GaitReference)
        setattr(bad, field, val)
        with pytest.raises(ValueError, match=match):
            codec.decode(bad)
    bad = deserialize_message(codec.encode(0, "left_stance", **kw), GaitReference)
    bad.pelvis_pose.orientation.w = 0.5
    with pytest.raises(ValueError, match="quaternion is not unit"):
        codec.decode(bad)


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


def test_serialize_gives_equal_bytes_for_equal_messages_and_decodes():
    """cdr_template.serialize: rosbags CDR with zeroed padding, so two equal DiagnosticArrays
    give the same bytes (what makes /dynamics/admissibility repeat byte for byte across runs)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.serialization import deserialize_message
    from archie_interfaces import cdr_template as cdr

    def msg(value):
        st = DiagnosticStatus(level=DiagnosticStatus.WARN, name="torque_node: admissibility", hardware_id="archie",
                              message="x" * 3, values=[KeyValue(key="zmp_margin_m", value=value)])
        arr = DiagnosticArray(status=[st])
        arr.header.stamp.sec, arr.header.stamp.nanosec = 1, 5_000_000
        return arr
    a, b = cdr.serialize(msg("0.1")), cdr.serialize(msg("0.1"))
    assert a == b
    back = deserialize_message(a, DiagnosticArray)
    assert back == msg("0.1")
    assert cdr.serialize(msg("0.12")) != a


def test_msg_store_defines_types_as_jazzy():
    """archie_interfaces.msg_store (the store the templates serialize with: the types in use,
    parsed from the installed .msg files) defines every type as rosbags' ROS2_JAZZY store does,
    so the CDR bytes are the same (an empty message too: rosidl's one-byte member)."""
    from archie_interfaces import msg_store
    checked = 0
    for typename in sorted(STORE.fielddefs):
        try:
            defs = msg_store.definitions(typename)
        except FileNotFoundError:  # its message package is not installed here
            continue
        for name, (consts, fields) in defs.items():
            assert (list(consts), list(fields)) == tuple(list(x) for x in STORE.fielddefs[name][:2]), name
        checked += 1
    assert checked >= 100
    for typename in ("sensor_msgs/msg/JointState", "archie_msgs/msg/GaitReference", "rosgraph_msgs/msg/Clock"):
        assert typename in msg_store.typestore_with(typename).types
