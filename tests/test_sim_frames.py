"""Frame and wrench algebra of the simulator (numpy only), checked against independent formulas."""
from __future__ import annotations

import numpy as np
import pytest

from archie_description.frames import matrix_from_quat_xyzw, pose_matrix, pose_to_matrix, quat_xyzw_from_matrix
from archie_sim.sim_contacts import (ankle_sensor_to_sole, cop_in_sole_m, transform_wrench,
                                     wrench_at_point_in_frame, zmp_in_world_m)
from archie_sim.sim_frames import (cross3, inertial_pose_from_link, link_pose_from_inertial,
                                   link_twist_from_inertial, sum_cross3, tilt_rad)
from archie_sim.sim_servo import per_joint, servo_torque_nm

RNG = np.random.default_rng(7)


def random_rot() -> np.ndarray:
    q = RNG.normal(size=4)
    return matrix_from_quat_xyzw(q / np.linalg.norm(q))


def test_quaternion_round_trip_and_rotation():
    for _ in range(50):
        r = random_rot()
        assert np.allclose(r.T @ r, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(r), 1.0)
        assert np.allclose(matrix_from_quat_xyzw(quat_xyzw_from_matrix(r)), r, atol=1e-12)
    # 90 deg about z maps x to y
    assert np.allclose(matrix_from_quat_xyzw([0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)]) @ [1, 0, 0], [0, 1, 0])
    assert quat_xyzw_from_matrix(matrix_from_quat_xyzw([0, 0, 0, -1.0])).tolist() == [0, 0, 0, 1.0]  # w >= 0


def test_conversions_validate_the_quaternion():
    for bad in ([0, 0, 0, 0], [0, 0, 0, 1.01], [np.nan, 0, 0, 1]):
        with pytest.raises(ValueError, match="quaternion"):
            matrix_from_quat_xyzw(bad)
    with pytest.raises(ValueError, match="position"):
        pose_matrix([np.inf, 0, 0], [0, 0, 0, 1])

    class Vec:
        def __init__(self, **kw):
            self.__dict__.update(kw)
    q = np.array([0.1, -0.2, 0.3, 0.9]) / np.linalg.norm([0.1, -0.2, 0.3, 0.9])
    pose = Vec(position=Vec(x=1.0, y=2.0, z=3.0), orientation=Vec(**dict(zip("xyzw", q * 1.0005))))
    t = pose_to_matrix(pose)    # a message quaternion a little off unit is normalised (tolerance 1e-3)
    assert np.allclose(t[:3, :3], matrix_from_quat_xyzw(q), atol=1e-15) and t[:3, 3].tolist() == [1.0, 2.0, 3.0]
    assert np.allclose(t, pose_matrix([1, 2, 3], q), atol=1e-15)


def test_cross_helpers_match_numpy():
    a, b = RNG.normal(size=(6, 3)), RNG.normal(size=(6, 3))
    assert np.allclose(cross3(a[0], b[0]), np.cross(a[0], b[0]))
    assert np.allclose(sum_cross3(a, b), np.cross(a, b).sum(axis=0))


def test_link_pose_and_twist_from_inertial_frame():
    local_pos, local_q = np.array([0.075, 0.0, -0.015]), quat_xyzw_from_matrix(random_rot())
    r_link, p_link = random_rot(), RNG.normal(size=3)
    com_pos, com_q = inertial_pose_from_link(p_link, r_link, local_pos, local_q)
    p2, r2 = link_pose_from_inertial(com_pos, com_q, local_pos, local_q)
    assert np.allclose(p2, p_link, atol=1e-12) and np.allclose(r2, r_link, atol=1e-12)
    # rigid-body velocity of the link origin, checked by finite differences of the motion
    w, v_com = RNG.normal(size=3), RNG.normal(size=3)
    v_link, _ = link_twist_from_inertial(v_com, w, com_pos, p_link)
    h = 1e-7
    theta = np.linalg.norm(w) * h
    k = w / np.linalg.norm(w)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    dr = np.eye(3) + np.sin(theta) * kx + (1 - np.cos(theta)) * kx @ kx
    p_later = com_pos + v_com * h + dr @ (p_link - com_pos)
    assert np.allclose((p_later - p_link) / h, v_link, atol=1e-6)
    assert np.isclose(tilt_rad(np.eye(3)), 0.0)
    c, s = np.cos(0.3), np.sin(0.3)
    assert np.isclose(tilt_rad(np.array([[1, 0, 0], [0, c, -s], [0, s, c]])), 0.3)


def test_contact_wrench_cop_and_zmp():
    # Two point forces on a sole at (1, 2, 0), yawed 90 deg: CoP is the force-weighted mean.
    r = matrix_from_quat_xyzw([0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    origin = np.array([1.0, 2.0, 0.0])
    pts = np.array([[1.05, 2.0, 0.0], [0.95, 2.02, 0.0]])
    forces = np.array([[0.0, 0.0, 30.0], [0.0, 0.0, 10.0]])
    w = wrench_at_point_in_frame(pts, forces, origin, r)
    cop_world = (pts * forces[:, 2:3]).sum(axis=0) / 40.0
    cop = cop_in_sole_m(w, 1.0)
    assert np.allclose(origin + r @ cop, cop_world)
    assert np.allclose(zmp_in_world_m([w], [(origin, r)], 1.0)[:2], cop_world[:2])
    assert np.all(np.isnan(cop_in_sole_m(np.zeros(6), 1.0)))


def test_transform_wrench_preserves_power():
    """A wrench moved between frames does the same work on the same twist."""
    wa, r_ba, p = RNG.normal(size=6), random_rot(), RNG.normal(size=3)
    wb = transform_wrench(wa, p, r_ba)
    v_b, w_b = RNG.normal(size=3), RNG.normal(size=3)   # twist at origin b, in b
    w_a = r_ba.T @ w_b
    v_a = r_ba.T @ (v_b + np.cross(w_b, p))
    assert np.isclose(wb[:3] @ v_b + wb[3:] @ w_b, wa[:3] @ v_a + wa[3:] @ w_a)


def test_ankle_sensor_sign_and_frame():
    """A foot at rest on the ground: the parent pushes it down by the ground force plus weight;
    the published ankle wrench is the opposite, at the sole origin, in the sole frame."""
    r = random_rot()
    joint = np.array([0.3, -0.1, 0.04])
    sole = joint + r @ np.array([0.0, 0.0, -0.04])
    f_on_foot_in_joint = np.array([0.0, 0.0, -20.0])  # from the parent, joint frame (sole axes)
    w = ankle_sensor_to_sole(np.concatenate([f_on_foot_in_joint, [0.1, 0.0, 0.0]]), joint, r, sole, r)
    assert np.allclose(w[:3], [0, 0, 20.0])
    assert np.allclose(w[3:], [-0.1, 0, 0])  # force along the joint-sole line adds no moment


def test_servo_law_clamps_and_expands_gains():
    names = ["left_knee", "right_ankle_roll"]
    kp = per_joint(names, {"knee": 300.0, "ankle_roll": 200.0})
    assert kp.tolist() == [300.0, 200.0]
    with pytest.raises(ValueError, match="hip_roll"):
        per_joint(["left_hip_roll"], {"knee": 1.0})
    tau = servo_torque_nm(np.array([0.1, 0.0]), np.zeros(2), np.array([0.0, 1.0]), np.zeros(2),
                          np.array([0.0, 2.0]), kp, np.array([2.0, 0.5]), np.array([15.0, 15.0]))
    assert tau.tolist() == [15.0, 0.0]  # 30 N m clamped; 1 - 0.5*2 = 0


def test_contact_wrench_fast_path_matches_numpy_path():
    """contact_wrench_in_frame (plain floats) == contact_points_to_world_forces + wrench_at_point_in_frame,
    on synthetic pybullet contact tuples with normal and both friction directions."""
    from archie_sim.sim_contacts import contact_points_to_world_forces, contact_wrench_in_frame
    pts = []
    for _ in range(5):
        c = [None] * 14
        c[6] = tuple(RNG.normal(size=3))
        n = RNG.normal(size=3)
        c[7] = tuple(n / np.linalg.norm(n))
        c[9], c[10], c[12] = (float(x) for x in RNG.normal(size=3))
        c[11], c[13] = tuple(RNG.normal(size=3)), tuple(RNG.normal(size=3))
        pts.append(tuple(c))
    origin, r = RNG.normal(size=3), random_rot()
    fast = contact_wrench_in_frame(pts, origin, r)
    slow = wrench_at_point_in_frame(*contact_points_to_world_forces(pts), origin, r)
    assert np.allclose(fast, slow, atol=1e-12)
    assert np.array_equal(contact_wrench_in_frame([], origin, r), np.zeros(6))
