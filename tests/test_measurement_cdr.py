"""archie_dynamics.measurement_cdr reads the torque node's measurements from their CDR as rclpy
deserializes them: JointState (any names, empty and full sequences), Imu and WrenchStamped
serialized the way the rmw writes them (rosbags: archie_interfaces.cdr_template.serialize), and
the simulator's template bytes; non-CDR data raises ValueError."""
from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header

from archie_dynamics import measurement_cdr as mc
from archie_interfaces import cdr_template as cdr
from archie_interfaces.stamps import from_time_msg, to_time_msg


def _header(stamp_ns, frame=""):
    return Header(stamp=to_time_msg(stamp_ns), frame_id=frame)


@pytest.mark.parametrize("names,pos,vel,frame", [
    (["a", "bb", "ccc"], [1.0, -2.5, 3e-300], [0.1, 0.2, float("nan")], ""),
    (["left_hip_yaw"] * 2, [0.0, 1.0], [], "base"),
    ([], [], [], "x"),
    (["j1"], [], [7.0], "abcde"),
    ([f"joint_{i}" for i in range(10)], list(np.linspace(-1, 1, 10)), list(np.linspace(2, 3, 10)), "world"),
])
def test_joint_state(names, pos, vel, frame):
    for stamp in (0, 5_000_000, 12_345_678_901):
        msg = JointState(header=_header(stamp, frame), name=names, position=pos, velocity=vel, effort=[1.0] * len(pos))
        data = cdr.serialize(msg)
        got = mc.joint_state(data)
        ref = deserialize_message(data, JointState)
        assert got[0] == from_time_msg(ref.header.stamp) == mc.stamp_ns(data)
        assert got[1] == list(ref.name)
        for a, b in ((got[2], ref.position), (got[3], ref.velocity)):
            assert np.asarray(a, float).tobytes() == np.asarray(b, float).tobytes()


def test_imu_and_wrench():
    rng = np.random.default_rng(6)
    for frame in ("", "imu_link", "left_sole_xy"):
        v = rng.normal(size=16)
        msg = Imu(header=_header(987_654_321, frame))
        msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = v[:4]
        msg.orientation_covariance = list(v[4:13])
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = v[13:16]
        stamp, quat, gyro = mc.imu(cdr.serialize(msg))
        assert stamp == 987_654_321 and quat == tuple(v[:4]) and gyro == tuple(v[13:16])
        w = WrenchStamped(header=_header(42, frame))
        w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = v[:3]
        w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = v[3:6]
        assert mc.wrench_stamped(cdr.serialize(w)) == (42, tuple(v[:6]))


def test_the_simulators_templates():
    names = [f"j{i}" for i in range(10)]
    data = cdr.joint_state_template(names).encode(5_000_000, list(np.arange(30.0)))
    assert mc.joint_state(data) == (5_000_000, names, tuple(np.arange(10.0)), tuple(np.arange(10.0, 20.0)))
    data = cdr.wrench_stamped_template("left_sole").encode(7, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    assert mc.wrench_stamped(data) == (7, (1.0, 2.0, 3.0, 4.0, 5.0, 6.0))


def test_not_cdr():
    data = bytearray(cdr.serialize(WrenchStamped(header=_header(1, "a"))))
    data[1] = 0  # big-endian encapsulation
    with pytest.raises(mc.CdrError):
        mc.wrench_stamped(bytes(data))
    with pytest.raises(mc.CdrError):  # a string longer than the data
        mc.joint_state(b"\x00\x01\x00\x00\x01\x00\x00\x00\x00\x00\x00\x00\xff\xff\xff\x7f")
    with pytest.raises(mc.CdrError):  # truncated
        mc.imu(cdr.serialize(Imu())[:40])


def _messages(names):
    """Good and bad measurements (each part) as the torque node receives them."""
    import math
    good_js = JointState(header=_header(10), name=names, position=[0.1] * 10, velocity=[0.0] * 10)
    bad = [("joint_states", JointState(header=_header(10), name=names, position=[0.1] * 9 + [math.nan],
                                       velocity=[0.0] * 10)),
           ("joint_states", JointState(header=_header(10), name=names[::-1], position=[0.1] * 10, velocity=[0.0] * 10)),
           ("joint_states", JointState(header=_header(10), name=names[:9] + ["x"], position=[0.1] * 10,
                                       velocity=[0.0] * 10)),
           ("joint_states", JointState(header=_header(10), name=names, position=[0.1] * 10, velocity=[])),
           ("imu", Imu(header=_header(10))),  # a zero quaternion
           ("left", WrenchStamped(header=_header(10)))]
    imu = Imu(header=_header(10))
    imu.orientation.w, imu.angular_velocity.z = 1.0, math.inf
    bad.append(("imu", imu))
    w = WrenchStamped(header=_header(10))
    w.wrench.torque.y = math.nan
    bad.append(("right", w))
    ok_imu = Imu(header=_header(10))
    ok_imu.orientation.z, ok_imu.orientation.w = 0.6, 0.8
    return [("joint_states", good_js), ("imu", ok_imu), *bad]


def test_the_checks_are_the_message_path_checks():
    """parse_measurement_cdr gives what the rclpy message path (parse_joint_states, parse_imu,
    parse_ankle_wrench) gives: the same values, or the same ValueError text."""
    from archie_description.model import load_model

    from archie_dynamics.balance_messages import parse_ankle_wrench, parse_imu, parse_joint_states, parse_measurement_cdr
    names = list(load_model().joint_names)
    parse = {"joint_states": lambda m: parse_joint_states(m, names), "imu": parse_imu}
    for part, msg in _messages(names):
        data = cdr.serialize(msg)
        try:
            want = parse.get(part, parse_ankle_wrench)(msg)
        except ValueError as exc:
            with pytest.raises(ValueError) as got:
                parse_measurement_cdr(part, data, names)
            assert str(got.value) == str(exc), part
            continue
        stamp, got = parse_measurement_cdr(part, data, names)
        assert stamp == 10
        for a, b in zip(got if isinstance(got, tuple) else (got,), want if isinstance(want, tuple) else (want,)):
            assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), part


def test_names_decoded_once_and_checked_each_time():
    """Alternating name lists of equal lengths and frame ids of different lengths: each message its own names."""
    for names, frame in [(["ab", "cd"], ""), (["ab", "ce"], ""), (["ab", "cd"], "xyz"), (["ab", "cd"], ""), ([], "")]:
        data = cdr.serialize(JointState(header=_header(3, frame), name=names, position=[1.0] * len(names),
                                        velocity=[2.0] * len(names)))
        got = mc.joint_state(data)
        assert got[1] == names and got[2] == (1.0,) * len(names) and got[3] == (2.0,) * len(names)
        got[1].append("changed by the caller")
        assert mc.joint_state(data)[1] == names
