"""torque_node: feedforward joint torques, foot wrenches, ZMP and admissibility per reference tick.

Subscribes /gait/reference (archie_msgs/GaitReference: one tick of the plan, decoded and
checked by archie_interfaces.gait_reference) and publishes, with the reference's stamp:
/archie/joint_command (JointState: reference position, velocity; effort = inverse-dynamics
torque, model joint order), /dynamics/{left,right}_foot_wrench (sole frames), /dynamics/zmp
(world) and /dynamics/admissibility (DiagnosticArray).
A reference without accelerations (empty array) gets them by backward difference of the
velocities of the previous tick (zero for the first tick). Bad input (non-finite, outside the
model's joint limits plus a margin, beyond the velocity/acceleration limits, stamped far from
the node's clock: archie_interfaces.plausibility) is dropped and logged, at most one line per
field per second; a tick whose inverse dynamics is not finite is dropped likewise: nothing
non-finite is published.
A reference for a tick already answered is a retry (the gait re-sends a tick when the lockstep
simulator re-publishes its clock): the command sent for it is published again, unchanged.
"""
from __future__ import annotations

import sys
from collections import OrderedDict

import numpy as np
from archie_description.model import load_model
from archie_interfaces import cdr_template as cdr
from archie_interfaces import topics
from archie_interfaces.gait_reference import GaitReferenceCodec
from archie_interfaces.parameters import declare
from archie_interfaces.plausibility import InputError, JointBounds, reject_key
from archie_interfaces.ros_common import MatchWatch, RateLimitedLog, publisher_for, spin_node, subscription_for
from archie_interfaces.stamps import from_time_msg, to_time_msg
from rclpy.node import Node

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Header

from .params import SPEC, validate
from .solver import InverseDynamics



def _output_templates(joint_names) -> dict:
    """CdrTemplates of the per-tick outputs: joint command (position, velocity, effort in model
    order), foot wrenches in the sole frames, ZMP in world."""
    return {"command": cdr.joint_state_template(joint_names), "zmp": cdr.point_stamped_template("world"),
            **{leg: cdr.wrench_stamped_template(f"{leg}_sole") for leg in ("left", "right")}}


class TorqueNode(Node):
    def __init__(self):
        super().__init__("torque_node")
        self.cfg = validate(declare(self, SPEC))  # ValueError: spin_node refuses to start (exit 2)
        self.model = load_model()
        self.joint_names = list(self.model.joint_names)
        self.dyn = InverseDynamics(self.model, self.cfg.friction_coefficient, self.cfg.double_support_root)
        self.codec = GaitReferenceCodec(self.joint_names)
        self.bounds = JointBounds.from_model(self.model, self.cfg.joint_position_margin_rad,
                                             acceleration_rad_s2=self.cfg.max_joint_acceleration_rad_s2)
        self.reject = RateLimitedLog(self.get_logger().warning)
        self.use_sim_time = bool(self.get_parameter("use_sim_time").value)
        self.prev_velocity: tuple[int, np.ndarray] | None = None
        self.sent_commands: OrderedDict[int, bytes] = OrderedDict()  # stamp -> serialized command, last buffer_size
        self.cdr = _output_templates(self.joint_names)
        self.pub_cmd = publisher_for(self, topics.JOINT_COMMAND)
        self.pub_wrench = {leg: publisher_for(self, topics.DYNAMICS_FOOT_WRENCH[leg])
                           for leg in ("left", "right")}
        self.pub_zmp = publisher_for(self, topics.DYNAMICS_ZMP)
        self.pub_diag = publisher_for(self, topics.DYNAMICS_ADMISSIBILITY)
        subs = [subscription_for(self, topics.GAIT_REFERENCE, self.on_reference)]
        self.match_watch = MatchWatch(self, [self.pub_cmd, *self.pub_wrench.values(), self.pub_zmp, self.pub_diag, *subs])
        self.get_logger().info(
            f"torque_node ready: mu={self.cfg.friction_coefficient}, split=zmp_ratio, "
            f"double-support root={self.cfg.double_support_root}")

    # -- input ---------------------------------------------------------------------------
    def on_reference(self, msg) -> None:
        try:
            # stamps are sim time: checked against the node's clock under use_sim_time only
            now_ns = self.get_clock().now().nanoseconds if self.use_sim_time else 0
            ref = self.codec.decode(msg, bounds=self.bounds, now_ns=now_ns,
                                    max_stamp_offset_s=self.cfg.max_stamp_offset_s)
        except ValueError as exc:
            self.reject(reject_key(exc), f"dropping {topics.GAIT_REFERENCE.name} stamped {from_time_msg(msg.header.stamp)} ns: "
                               f"{exc}")
            return
        if ref.stamp_ns in self.sent_commands:
            self.get_logger().info(f"reference stamped {ref.stamp_ns} ns again (lockstep retry): re-sending its command")
            self.pub_cmd.publish(self.sent_commands[ref.stamp_ns])
            return
        self._answer(ref)

    # -- output --------------------------------------------------------------------------
    def _answer(self, ref) -> None:
        stamp_ns, q, qd, qdd = ref.stamp_ns, ref.q, ref.qd, ref.qdd
        if qdd is None:
            if self.prev_velocity is not None and self.prev_velocity[0] < stamp_ns:
                qdd = (qd - self.prev_velocity[1]) / ((stamp_ns - self.prev_velocity[0]) * 1e-9)
            else:
                qdd = np.zeros_like(qd)
            try:
                self.bounds.acceleration(qdd, "acceleration (from the velocities)")
            except InputError as exc:
                self.reject(exc.field, f"dropping {topics.GAIT_REFERENCE.name} stamped {stamp_ns} ns: {exc}")
                return
        self.prev_velocity = (stamp_ns, qd)
        try:
            res = self.dyn.sample(q, qd, qdd, ref.phase, ref.pelvis_in_world)
        except Exception as exc:  # keep running whatever the reference holds
            self.reject("inverse dynamics", f"inverse dynamics failed for tick {stamp_ns} ns: {exc}")
            return
        bad = [name for name, v in (("effort", res.tau_nm[0]), ("foot wrench", res.foot_wrench[0]),
                                    ("zmp", res.zmp_m[0])) if not np.isfinite(v).all()]
        if bad:  # never publish a non-finite command or measurement
            self.reject("inverse dynamics", f"dropping tick {stamp_ns} ns: inverse dynamics gave non-finite "
                                            f"{', '.join(bad)}")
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
        header = Header(stamp=to_time_msg(stamp_ns))
        self.pub_diag.publish(cdr.serialize(self._diagnostics(header, ref.phase, res)))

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
