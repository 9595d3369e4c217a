"""Synthetic Archie run bags (ROS-free) for tests and the analysis benchmark.

`synthetic_walk()` makes a physically consistent run at the control rate: the nominal
posture plus small smooth joint motions, the pelvis drifting forward; foot wrenches that
balance the whole-body Newton-Euler equations (the base residual of RNEA is zero) split
between the feet by a support schedule; feedforward torques from the reference motion,
applied torques from the measured motion (reference + a known tracking error), CoP/ZMP from
the wrenches. `write_synthetic_bag()` writes every interfaces.md topic with it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .analysis.kinematics import LEGS, PinocchioRobot
from .bag_topics import SUITE_TOPICS
from .bag_writer import BagWriter


@dataclass
class SyntheticWalk:
    dt_s: float
    stamps_ns: np.ndarray                      # (N,) tick stamps k*dt
    joint_names: tuple
    q_ref: np.ndarray                          # (N, 10) rad
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    q_meas: np.ndarray
    qd_meas: np.ndarray
    pelvis_pos_ref: np.ndarray                 # (N, 3) world m
    pelvis_quat_ref: np.ndarray                # (N, 4) xyzw
    pelvis_pos_meas: np.ndarray
    pelvis_quat_meas: np.ndarray
    pelvis_twist_meas: np.ndarray              # (N, 6) pelvis frame (v, w)
    tau_ff: np.ndarray                         # (N, 10) N m
    tau_applied: np.ndarray
    wrench_ref: dict                           # leg -> (N, 6) sole frame
    wrench_meas: dict
    zmp_ref: np.ndarray                        # (N, 3) world
    zmp_meas: np.ndarray
    com_ref: np.ndarray
    com_meas: np.ndarray
    phase: list
    fall_index: int | None
    real_time_factor: float
    urdf: str = field(repr=False, default="")

    @property
    def n(self) -> int:
        return len(self.stamps_ns)


def _smoothstep(u):
    u = np.clip(u, 0.0, 1.0)
    return 10 * u**3 - 15 * u**4 + 6 * u**5, 30 * u**2 - 60 * u**3 + 30 * u**4, 60 * u - 180 * u**2 + 120 * u**3


def _phase_weights(t_s: np.ndarray, duration_s: float):
    """Support schedule: double (0.5/0.5), left stance, double, right stance, double."""
    u = t_s / duration_s
    w_left = np.full_like(t_s, 0.5)
    phase = np.array(["double_support"] * len(t_s), dtype=object)
    left = (u >= 0.25) & (u < 0.45)
    right = (u >= 0.55) & (u < 0.75)
    w_left[left], phase[left] = 1.0, "left_stance"
    w_left[right], phase[right] = 0.0, "right_stance"
    return w_left, list(phase)


def _balanced_wrenches(robot: PinocchioRobot, qconf, v, a, w_left: float):
    """Ground wrenches (sole frames) that cancel the RNEA base residual: the total ground
    force F acts at the ZMP p; foot i carries w_i F at its own centre of pressure
    c_i + (p - sum_j w_j c_j) (so sum_i w_i p_i = p) plus w_i of the free yaw moment.
    Returns (wrenches {leg: 6}, joint torques (10,), base residual (6,))."""
    tau0 = robot.rnea(qconf, v, a)
    oMb = robot.data.oMi[1]
    total = oMb.act(pin.Force(tau0[:3], tau0[3:6]))   # world axes, about the world origin
    F, T = total.linear, total.angular
    p = np.array([-T[1] / F[2], T[0] / F[2], 0.0])
    T_p = T - np.cross(p, F)                           # only z left
    weights = dict(zip(LEGS, (w_left, 1.0 - w_left)))
    soles = {leg: robot.data.oMf[robot.sole_frame[leg]] for leg in LEGS}
    centre = sum(weights[leg] * np.array([soles[leg].translation[0], soles[leg].translation[1], 0.0])
                 for leg in LEGS)
    wrenches = {}
    for leg in LEGS:
        o, R = soles[leg].translation, soles[leg].rotation
        p_i = np.array([o[0], o[1], 0.0]) + (p - centre)
        f_i = weights[leg] * F
        tau_o = np.cross(p_i - o, f_i) + weights[leg] * T_p
        wrenches[leg] = np.concatenate([R.T @ f_i, R.T @ tau_o])
    tau = robot.rnea(qconf, v, a, {leg: w for leg, w in wrenches.items() if np.any(w)})
    return wrenches, tau[6:], tau[:6]


def cop_in_world(robot_sole_poses, wrenches) -> np.ndarray:
    """Centre of pressure on the ground plane z=0 from sole wrenches (world m; NaN if no load)."""
    F = np.zeros(3)
    T = np.zeros(3)
    for leg, (R, p) in robot_sole_poses.items():
        w = wrenches[leg]
        f = R @ w[:3]
        F += f
        T += R @ w[3:] + np.cross(p, f)
    if F[2] <= 1e-6:
        return np.full(3, np.nan)
    return np.array([-T[1] / F[2], T[0] / F[2], 0.0])


def synthetic_walk(duration_s: float = 4.0, rate_hz: float = 200.0, distance_m: float = 0.10,
                   tracking_amplitude_rad: float = 0.01, fall_at_s: float | None = None,
                   real_time_factor: float = 0.8, robot: PinocchioRobot | None = None) -> SyntheticWalk:
    robot = robot or PinocchioRobot()
    model = robot.model
    dt = 1.0 / rate_hz
    dt_ns = int(round(1e9 / rate_hz))
    n = int(round(duration_s * rate_hz)) + 1
    stamps = np.arange(n, dtype=np.int64) * dt_ns
    t = stamps * 1e-9
    nj = len(model.joint_names)
    j = np.arange(nj)
    q0 = model.nominal_joint_positions_rad()
    # reference: nominal + 0.05 rad sines (0.5 Hz, phase per joint)
    w = 2 * math.pi * 0.5
    ph = t[:, None] * w + j[None, :] * 0.6
    q_ref = q0 + 0.05 * np.sin(ph)
    qd_ref = 0.05 * w * np.cos(ph)
    qdd_ref = -0.05 * w * w * np.sin(ph)
    # measured = reference + known tracking error (1.3 Hz)
    wm = 2 * math.pi * 1.3
    pm_ = t[:, None] * wm + j[None, :] * 0.7
    a_tr = tracking_amplitude_rad
    q_meas = q_ref + a_tr * np.sin(pm_)
    qd_meas = qd_ref + a_tr * wm * np.cos(pm_)
    qdd_meas = qdd_ref - a_tr * wm * wm * np.sin(pm_)

    def pelvis(offset_x_amp: float):
        s, sd, sdd = _smoothstep(t / duration_s)
        wy, wz, wth, wx = 2 * math.pi * 0.5, 2 * math.pi * 1.0, 2 * math.pi * 0.4, 2 * math.pi * 0.9
        pos = np.stack([distance_m * s + offset_x_amp * np.sin(wx * t), 0.01 * np.sin(wy * t),
                        model.nominal_pelvis_height_m + 0.005 * np.sin(wz * t)], axis=1)
        vel = np.stack([distance_m * sd / duration_s + offset_x_amp * wx * np.cos(wx * t),
                        0.01 * wy * np.cos(wy * t), 0.005 * wz * np.cos(wz * t)], axis=1)
        acc = np.stack([distance_m * sdd / duration_s**2 - offset_x_amp * wx * wx * np.sin(wx * t),
                        -0.01 * wy * wy * np.sin(wy * t), -0.005 * wz * wz * np.sin(wz * t)], axis=1)
        th = 0.02 * np.sin(wth * t)                     # pitch about y
        thd = 0.02 * wth * np.cos(wth * t)
        thdd = -0.02 * wth * wth * np.sin(wth * t)
        quat = np.stack([np.zeros(n), np.sin(th / 2), np.zeros(n), np.cos(th / 2)], axis=1)
        return pos, vel, acc, th, thd, thdd, quat

    w_left, phase = _phase_weights(t, duration_s)
    out = {}
    for kind, qs, qds, qdds, offx in (("ref", q_ref, qd_ref, qdd_ref, 0.0), ("meas", q_meas, qd_meas, qdd_meas, 0.002)):
        pos, vel, acc, th, thd, thdd, quat = pelvis(offx)
        taus = np.zeros((n, nj))
        wr = {leg: np.zeros((n, 6)) for leg in LEGS}
        zmp = np.zeros((n, 3))
        com = np.zeros((n, 3))
        twist = np.zeros((n, 6))
        for k in range(n):
            R = pin.utils.rpyToMatrix(0.0, th[k], 0.0)
            omega = np.array([0.0, thd[k], 0.0])
            v_lin = R.T @ vel[k]
            a_lin = R.T @ acc[k] - np.cross(omega, v_lin)
            qconf = robot.configuration(pos[k], quat[k], qs[k])
            v = np.concatenate([v_lin, omega, qds[k]])
            a = np.concatenate([a_lin, [0.0, thdd[k], 0.0], qdds[k]])
            pin.forwardKinematics(robot.pm, robot.data, qconf)
            pin.updateFramePlacements(robot.pm, robot.data)
            soles = {leg: (robot.data.oMf[f].rotation.copy(), robot.data.oMf[f].translation.copy())
                     for leg, f in robot.sole_frame.items()}
            wrenches, taus[k], _ = _balanced_wrenches(robot, qconf, v, a, w_left[k])
            for leg in LEGS:
                wr[leg][k] = wrenches[leg]
            zmp[k] = cop_in_world(soles, wrenches)
            com[k] = robot.com_in_world_m(qconf)
            twist[k] = np.concatenate([v_lin, omega])
        out[kind] = (pos, quat, taus, wr, zmp, com, twist)
    fall_index = None if fall_at_s is None else int(round(fall_at_s * rate_hz))
    from archie_description.urdf import urdf_string
    return SyntheticWalk(
        dt_s=dt, stamps_ns=stamps, joint_names=model.joint_names,
        q_ref=q_ref, qd_ref=qd_ref, qdd_ref=qdd_ref, q_meas=q_meas, qd_meas=qd_meas,
        pelvis_pos_ref=out["ref"][0], pelvis_quat_ref=out["ref"][1],
        pelvis_pos_meas=out["meas"][0], pelvis_quat_meas=out["meas"][1], pelvis_twist_meas=out["meas"][6],
        tau_ff=out["ref"][2], tau_applied=out["meas"][2],
        wrench_ref=out["ref"][3], wrench_meas=out["meas"][3],
        zmp_ref=out["ref"][4], zmp_meas=out["meas"][4], com_ref=out["ref"][5], com_meas=out["meas"][5],
        phase=phase, fall_index=fall_index, real_time_factor=real_time_factor, urdf=urdf_string(model))


class _Msgs:
    """rosbags message constructors of the Jazzy typestore."""

    def __init__(self, ts):
        T = ts.types
        self.ts = ts
        self.Time = T["builtin_interfaces/msg/Time"]
        self.Header = T["std_msgs/msg/Header"]
        self.T = T

    def stamp(self, ns: int):
        return self.Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))

    def header(self, ns: int, frame: str):
        return self.Header(stamp=self.stamp(ns), frame_id=frame)

    def joint_state(self, ns, names, pos, vel, eff):
        return self.T["sensor_msgs/msg/JointState"](
            header=self.header(ns, ""), name=list(names), position=np.asarray(pos, float),
            velocity=np.asarray(vel, float), effort=np.asarray(eff, float))

    def point(self, ns, xyz, frame="world"):
        P = self.T["geometry_msgs/msg/Point"]
        return self.T["geometry_msgs/msg/PointStamped"](header=self.header(ns, frame),
                                                        point=P(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2])))

    def wrench(self, ns, w, frame):
        V = self.T["geometry_msgs/msg/Vector3"]
        W = self.T["geometry_msgs/msg/Wrench"]
        return self.T["geometry_msgs/msg/WrenchStamped"](
            header=self.header(ns, frame), wrench=W(force=V(x=float(w[0]), y=float(w[1]), z=float(w[2])),
                                                    torque=V(x=float(w[3]), y=float(w[4]), z=float(w[5]))))

    def pose(self, pos, quat):
        T = self.T
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(pos[0]), y=float(pos[1]), z=float(pos[2])),
            orientation=T["geometry_msgs/msg/Quaternion"](x=float(quat[0]), y=float(quat[1]),
                                                          z=float(quat[2]), w=float(quat[3])))

    def diag(self, ns, name, level, message, values: dict):
        T = self.T
        st = T["diagnostic_msgs/msg/DiagnosticStatus"](
            level=level, name=name, message=message, hardware_id="archie",
            values=[T["diagnostic_msgs/msg/KeyValue"](key=k, value=str(v)) for k, v in values.items()])
        return T["diagnostic_msgs/msg/DiagnosticArray"](header=self.header(ns, ""), status=[st])


def write_synthetic_bag(path: str | Path, walk: SyntheticWalk, storage: str = "mcap",
                        exclude: tuple = (), latency_ns: int = 200_000, status_every: int = 20) -> dict[str, int]:
    """Write `walk` as a suite bag; bag time = stamp + latency (as recorded on sim time).
    Returns messages written per topic."""
    topics = [t for t in SUITE_TOPICS if t not in exclude]
    with BagWriter(path, storage) as bw:
        M = _Msgs(bw.typestore)
        for topic in topics:
            bw.add_topic(topic, SUITE_TOPICS[topic])
        want = set(topics)

        def put(topic, ns, msg):
            if topic in want:
                bw.write_msg(topic, int(ns) + latency_ns, msg)

        names = walk.joint_names
        put("/robot_description", 0, M.T["std_msgs/msg/String"](data=walk.urdf))
        put("/gait/walk_state", 0, M.T["std_msgs/msg/String"](data="standing"))
        T = M.T
        mg = None
        for k in range(walk.n):
            ns = int(walk.stamps_ns[k])
            if k == 1:
                put("/gait/walk_state", ns, T["std_msgs/msg/String"](data="walking"))
            put("/clock", ns, T["rosgraph_msgs/msg/Clock"](clock=M.stamp(ns)))
            # simulator measurements of tick k
            put("/joint_states", ns, M.joint_state(ns, names, walk.q_meas[k], walk.qd_meas[k], walk.tau_applied[k]))
            for leg in LEGS:
                put(f"/sim/{leg}_foot_wrench", ns, M.wrench(ns, walk.wrench_meas[leg][k], f"{leg}_sole"))
                ankle = walk.wrench_meas[leg][k].copy()
                ankle[2] -= 0.049 * 9.81 if mg is None else mg
                put(f"/sim/{leg}_ankle_wrench", ns, M.wrench(ns, ankle, f"{leg}_sole"))
            put("/sim/zmp", ns, M.point(ns, walk.zmp_meas[k]))
            odom = T["nav_msgs/msg/Odometry"](
                header=M.header(ns, "world"), child_frame_id="pelvis",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=M.pose(walk.pelvis_pos_meas[k], walk.pelvis_quat_meas[k]), covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](
                        linear=T["geometry_msgs/msg/Vector3"](*map(float, walk.pelvis_twist_meas[k][:3])),
                        angular=T["geometry_msgs/msg/Vector3"](*map(float, walk.pelvis_twist_meas[k][3:]))),
                    covariance=np.zeros(36)))
            put("/sim/pelvis_odometry", ns, odom)
            if k % status_every == 0 or k == walk.n - 1:
                fallen = walk.fall_index is not None and k >= walk.fall_index
                put("/sim/status", ns, M.diag(
                    ns, "sim_node", 2 if fallen else 0, "fallen: pelvis height below threshold" if fallen else "ok",
                    {"fallen": "true" if fallen else "false", "missed_commands": 0,
                     "real_time_factor": f"{walk.real_time_factor:.3f}", "tick": k}))
            # gait reference of tick k
            pt = T["trajectory_msgs/msg/JointTrajectoryPoint"](
                positions=walk.q_ref[k].copy(), velocities=walk.qd_ref[k].copy(),
                accelerations=walk.qdd_ref[k].copy(), effort=np.zeros(0),
                time_from_start=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0))
            put("/gait/joint_trajectory", ns, T["trajectory_msgs/msg/JointTrajectory"](
                header=M.header(ns, ""), joint_names=list(names), points=[pt]))
            put("/gait/joint_reference", ns, M.joint_state(ns, names, walk.q_ref[k], walk.qd_ref[k], np.zeros(0)))
            put("/gait/support_phase", ns, M.header(ns, walk.phase[k]))
            put("/gait/pelvis_reference", ns, T["geometry_msgs/msg/PoseStamped"](
                header=M.header(ns, "world"), pose=M.pose(walk.pelvis_pos_ref[k], walk.pelvis_quat_ref[k])))
            put("/gait/zmp_reference", ns, M.point(ns, walk.zmp_ref[k]))
            put("/gait/com_reference", ns, M.point(ns, walk.com_ref[k]))
            # torque node answer
            put("/archie/joint_command", ns, M.joint_state(ns, names, walk.q_ref[k], walk.qd_ref[k], walk.tau_ff[k]))
            for leg in LEGS:
                put(f"/dynamics/{leg}_foot_wrench", ns, M.wrench(ns, walk.wrench_ref[leg][k], f"{leg}_sole"))
            put("/dynamics/zmp", ns, M.point(ns, walk.zmp_ref[k]))
            put("/dynamics/admissibility", ns, M.diag(
                ns, "admissibility", 0, "ok", {"zmp_margin_m": "0.03", "min_normal_force_n": "0.0",
                                              "friction_ratio": "0.1"}))
        put("/gait/walk_state", int(walk.stamps_ns[-1]), T["std_msgs/msg/String"](data="done"))
        counts = dict(bw.counts)
    return counts
