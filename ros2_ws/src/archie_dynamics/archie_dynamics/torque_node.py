"""torque_node: feedforward joint torques, foot wrenches, ZMP and admissibility per reference tick.

Subscribes /gait/joint_trajectory (one point: positions, velocities, accelerations),
/gait/support_phase (std_msgs/Header, frame_id = phase) and /gait/pelvis_reference
(PoseStamped, world); pairs them by exact stamp (archie_dynamics.pairing) and publishes, with
the reference's stamp: /archie/joint_command (JointState: reference position, velocity;
effort = inverse-dynamics torque, model joint order), /dynamics/{left,right}_foot_wrench
(sole frames), /dynamics/zmp (world) and /dynamics/admissibility (DiagnosticArray).
A trajectory point without accelerations gets them by backward difference of the velocities
of the previous tick (zero for the first tick). Bad input is logged and dropped.
A trajectory for a tick already answered is a retry (the gait re-sends a tick when the lockstep
simulator re-publishes its clock): the command sent for it is published again, unchanged.
"""
from __future__ import annotations

import sys
from collections import OrderedDict

import numpy as np
from archie_description.model import load_model
from archie_interfaces import cdr_template as cdr
from archie_interfaces import topics
from archie_interfaces.ros_common import (MatchWatch, declare_from_spec, publisher_for, reorder_joints, spin_node,
                                          stamp_to_ns, subscription_for)
from rclpy.node import Node

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

from .pairing import ReferenceBuffer
from .params import PARAMETERS, validate
from .solver import PHASES, InverseDynamics



def pose_to_matrix(pose) -> np.ndarray:
    """geometry_msgs/Pose -> 4x4; ValueError on non-finite values or a zero quaternion."""
    p, o = pose.position, pose.orientation
    v = np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w], dtype=float)
    if not np.all(np.isfinite(v)):
        raise ValueError("pelvis pose has non-finite values")
    quat = v[3:]
    norm = np.linalg.norm(quat)
    if abs(norm - 1.0) > 1e-3:
        raise ValueError(f"pelvis orientation quaternion is not unit (norm {norm:.6g})")
    x, y, z, w = quat / norm
    t = np.eye(4)
    t[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    t[:3, 3] = v[:3]
    return t


def _output_templates(joint_names) -> dict:
    """CdrTemplates of the per-tick outputs: joint command (position, velocity, effort in model
    order), foot wrenches in the sole frames, ZMP in world."""
    return {"command": cdr.joint_state_template(joint_names), "zmp": cdr.point_stamped_template("world"),
            **{leg: cdr.wrench_stamped_template(f"{leg}_sole") for leg in ("left", "right")}}


class TorqueNode(Node):
    def __init__(self):
        super().__init__("torque_node")
        values = declare_from_spec(self, PARAMETERS)
        try:
            self.cfg = validate(values)
        except ValueError as exc:
            self.get_logger().fatal(f"refusing to start: {exc}")
            raise SystemExit(2)
        self.model = load_model()
        self.joint_names = list(self.model.joint_names)
        self.dyn = InverseDynamics(self.model, self.cfg.friction_coefficient, self.cfg.double_support_root,
                                   self.cfg.distribution_method)
        self.buffer = ReferenceBuffer(self.cfg.buffer_size)
        self.prev_velocity: tuple[int, np.ndarray] | None = None
        self.sent_commands: OrderedDict[int, bytes] = OrderedDict()  # stamp -> serialized command, last buffer_size
        self.cdr = _output_templates(self.joint_names)
        self.pub_cmd = publisher_for(self, topics.JOINT_COMMAND)
        self.pub_wrench = {leg: publisher_for(self, topics.DYNAMICS_FOOT_WRENCH[leg])
                           for leg in ("left", "right")}
        self.pub_zmp = publisher_for(self, topics.DYNAMICS_ZMP)
        self.pub_diag = publisher_for(self, topics.DYNAMICS_ADMISSIBILITY)
        subs = [subscription_for(self, topics.GAIT_JOINT_TRAJECTORY, self.on_trajectory),
                subscription_for(self, topics.GAIT_SUPPORT_PHASE, self.on_phase),
                subscription_for(self, topics.GAIT_PELVIS_REFERENCE, self.on_pelvis)]
        self.match_watch = MatchWatch(self, [self.pub_cmd, *self.pub_wrench.values(), self.pub_zmp, self.pub_diag, *subs])
        self.get_logger().info(
            f"torque_node ready: mu={self.cfg.friction_coefficient}, split={self.cfg.distribution_method}, "
            f"double-support root={self.cfg.double_support_root}")

    # -- input ---------------------------------------------------------------------------
    def _bad(self, stamp_ns: int, what: str, why: str) -> None:
        self.get_logger().error(f"dropping {what} stamped {stamp_ns} ns: {why}")
        self.buffer.reject(stamp_ns)

    def on_trajectory(self, msg: JointTrajectory) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        if len(msg.points) != 1:
            return self._bad(stamp, "joint trajectory", f"expected exactly one point, got {len(msg.points)}")
        point = msg.points[0]
        try:
            q = reorder_joints(msg.joint_names, point.positions, self.joint_names, "positions")
            qd = reorder_joints(msg.joint_names, point.velocities, self.joint_names, "velocities")
            if len(point.accelerations):
                qdd = reorder_joints(msg.joint_names, point.accelerations, self.joint_names, "accelerations")
            else:
                qdd = None
        except ValueError as exc:
            return self._bad(stamp, "joint trajectory", str(exc))
        if stamp in self.sent_commands:
            self.get_logger().info(f"trajectory stamped {stamp} ns again (lockstep retry): re-sending its command")
            self.pub_cmd.publish(self.sent_commands[stamp])
            return
        self._offer(stamp, "trajectory", (q, qd, qdd))

    def on_phase(self, msg: Header) -> None:
        stamp = stamp_to_ns(msg.stamp)
        if msg.frame_id not in PHASES:
            return self._bad(stamp, "support phase", f"unknown phase {msg.frame_id!r}; expected one of {list(PHASES)}")
        self._offer(stamp, "phase", msg.frame_id)

    def on_pelvis(self, msg: PoseStamped) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        if msg.header.frame_id not in ("world", ""):
            return self._bad(stamp, "pelvis reference", f"frame_id {msg.header.frame_id!r}, expected 'world'")
        try:
            pose = pose_to_matrix(msg.pose)
        except ValueError as exc:
            return self._bad(stamp, "pelvis reference", str(exc))
        self._offer(stamp, "pelvis", pose)

    def _offer(self, stamp: int, part: str, value) -> None:
        if stamp in self.sent_commands:  # the other parts of a retried tick: answered already
            return
        tick, warnings = self.buffer.offer(stamp, part, value)
        for w in warnings:
            self.get_logger().warning(w)
        if tick is not None:
            self._answer(stamp, tick)

    # -- output --------------------------------------------------------------------------
    def _answer(self, stamp_ns: int, tick) -> None:
        q, qd, qdd = tick["trajectory"]
        if qdd is None:
            if self.prev_velocity is not None and self.prev_velocity[0] < stamp_ns:
                qdd = (qd - self.prev_velocity[1]) / ((stamp_ns - self.prev_velocity[0]) * 1e-9)
            else:
                qdd = np.zeros_like(qd)
        self.prev_velocity = (stamp_ns, qd)
        try:
            res = self.dyn.sample(q, qd, qdd, tick["phase"], tick["pelvis"])
        except Exception as exc:  # keep running whatever the reference holds
            self.get_logger().error(f"inverse dynamics failed for tick {stamp_ns} ns: {exc}")
            return
        # serialized into templates (archie_interfaces.cdr_template): publish(bytes) skips rclpy's conversion
        cmd = self.cdr["command"].encode(stamp_ns, [*q.tolist(), *qd.tolist(), *res.tau_nm[0].tolist()])
        self.pub_cmd.publish(cmd)
        self.sent_commands[stamp_ns] = cmd
        while len(self.sent_commands) > self.cfg.buffer_size:
            self.sent_commands.popitem(last=False)
        for i, leg in enumerate(("left", "right")):
            self.pub_wrench[leg].publish(self.cdr[leg].encode(stamp_ns, res.foot_wrench[0, i].tolist()))
        self.pub_zmp.publish(self.cdr["zmp"].encode(stamp_ns, res.zmp_m[0].tolist()))
        header = Header()
        header.stamp.sec, header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        self.pub_diag.publish(self._diagnostics(header, tick["phase"], res))

    def _diagnostics(self, header: Header, phase: str, res) -> DiagnosticArray:
        margin, fn, fr = float(res.zmp_margin_m[0]), float(res.min_normal_force_n[0]), float(res.friction_ratio[0])
        problems = []
        if not fn > 0:
            problems.append(f"normal force {fn:.4g} N <= 0")
        if not margin >= 0:
            problems.append(f"ZMP {-margin:.4g} m outside the support polygon")
        if not fr <= self.cfg.friction_coefficient:
            problems.append(f"friction ratio {fr:.4g} > mu {self.cfg.friction_coefficient:g}")
        status = DiagnosticStatus(
            level=DiagnosticStatus.OK if not problems else DiagnosticStatus.WARN,
            name="torque_node: admissibility", hardware_id="archie",
            message="admissible" if not problems else "not admissible: " + "; ".join(problems),
            values=[KeyValue(key="zmp_margin_m", value=repr(margin)),
                    KeyValue(key="min_normal_force_n", value=repr(fn)),
                    KeyValue(key="friction_ratio", value=repr(fr)),
                    KeyValue(key="friction_coefficient", value=repr(self.cfg.friction_coefficient)),
                    KeyValue(key="phase", value=phase),
                    KeyValue(key="root", value=str(res.root[0])),
                    KeyValue(key="root_share", value=repr(float(res.root_share[0]))),
                    KeyValue(key="admissible", value=str(not problems).lower())])
        return DiagnosticArray(header=header, status=[status])


def main(args=None) -> int:
    return spin_node(TorqueNode, args)


if __name__ == "__main__":
    sys.exit(main())
