"""torque_node: the controller. Joint commands with Newton-Euler torques, foot wrenches, ZMP and
admissibility per tick; in mode stabilized also the balance controller (archie_control).

Subscribes /gait/reference (archie_msgs/GaitReference: one tick of the plan, decoded and
checked by archie_interfaces.gait_reference) and publishes, with the tick's stamp:
/archie/joint_command (JointState: position, velocity; effort = inverse-dynamics torque, model
joint order), /dynamics/{left,right}_foot_wrench (sole frames), /dynamics/zmp (world) and
/dynamics/admissibility (DiagnosticArray). archie_dynamics.command computes them (the in-process
runner calls the same code).
mode feedforward: a tick is answered when its reference arrives (ahead of time in lockstep).
mode stabilized: also subscribes /joint_states, /imu and /sim/{left,right}_ankle_wrench (the
robot's sensors; never the simulator's ground truth); tick k is answered when its reference and
all four measurements stamped k are in (the command of tick k depends on the measurement of
tick k), and /control/balance_state (archie_msgs/BalanceState) tells the estimate and the
correction. Measurements are checked like references (non-finite, wrong joint names, a zero
quaternion: dropped, logged rate-limited). Bad input (non-finite, outside the
model's joint limits plus a margin, beyond the velocity/acceleration limits, stamped far from
the node's clock: archie_interfaces.plausibility) is dropped and logged, at most one line per
field per second; a tick whose inverse dynamics is not finite is dropped likewise: nothing
non-finite is published.
A reference for a tick already answered is a retry (the gait re-sends a tick when the lockstep
simulator re-publishes its clock): the command sent for it is published again, unchanged.
"""
from __future__ import annotations

import math
import sys
from collections import OrderedDict
from functools import partial

from archie_description.model import load_model
from archie_interfaces import cdr_template as cdr
from archie_interfaces import topics
from archie_interfaces.gait_reference import GaitReferenceCodec
from archie_interfaces.parameters import declare
from archie_interfaces.plausibility import JointBounds, reject_key
from archie_interfaces.ros_common import MatchWatch, RateLimitedLog, publisher_for, spin_node, subscription_for
from archie_interfaces.stamps import from_time_msg
from rclpy.node import Node

from diagnostic_msgs.msg import DiagnosticStatus

from .balance_messages import BalanceStateTemplates, parse_measurement_cdr, sensor_readings
from .diagnostics_cdr import diagnostic_array_cdr
from .command import CommandCore, CommandError
from .params import SPEC, validate

DIAG_OK, DIAG_WARN = DiagnosticStatus.OK[0], DiagnosticStatus.WARN[0]  # the IDL bytes as ints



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
        self.codec = GaitReferenceCodec(self.joint_names)
        self.bounds = JointBounds.from_model(self.model, self.cfg.joint_position_margin_rad,
                                             acceleration_rad_s2=self.cfg.max_joint_acceleration_rad_s2)
        self.commander = CommandCore(self.model, self.cfg, self.bounds)
        self.stabilized = self.cfg.mode == "stabilized"
        self.reject = RateLimitedLog(self.get_logger().warning)
        self.use_sim_time = bool(self.get_parameter("use_sim_time").value)
        self.sent_commands: OrderedDict[int, bytes] = OrderedDict()  # stamp -> serialized command, last buffer_size
        self.pending_refs: OrderedDict[int, object] = OrderedDict()  # stabilized: references waiting for measurements
        self.pending_meas: OrderedDict[int, dict] = OrderedDict()    # stabilized: stamp -> {part: value}
        self.cdr = _output_templates(self.joint_names)
        self.pub_cmd = publisher_for(self, topics.JOINT_COMMAND)
        self.pub_wrench = {leg: publisher_for(self, topics.DYNAMICS_FOOT_WRENCH[leg])
                           for leg in ("left", "right")}
        self.pub_zmp = publisher_for(self, topics.DYNAMICS_ZMP)
        self.pub_diag = publisher_for(self, topics.DYNAMICS_ADMISSIBILITY)
        pubs = [self.pub_cmd, *self.pub_wrench.values(), self.pub_zmp, self.pub_diag]
        subs = [subscription_for(self, topics.GAIT_REFERENCE, self.on_reference)]
        if self.stabilized:
            self.pub_balance = publisher_for(self, topics.CONTROL_BALANCE_STATE)
            self.balance_cdr = BalanceStateTemplates()
            pubs.append(self.pub_balance)
            # raw: the measurements are read from their CDR (balance_messages.parse_measurement_cdr)
            subs += [subscription_for(self, topics.JOINT_STATES, partial(self.on_measurement, "joint_states"), raw=True),
                     subscription_for(self, topics.IMU, partial(self.on_measurement, "imu"), raw=True),
                     *(subscription_for(self, topics.SIM_ANKLE_WRENCH[leg], partial(self.on_measurement, leg), raw=True)
                       for leg in ("left", "right"))]
        self.match_watch = MatchWatch(self, [*pubs, *subs])
        self.get_logger().info(
            f"torque_node ready: mode={self.cfg.mode}, mu={self.cfg.friction_coefficient}, split=zmp_ratio, "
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
        if not self.stabilized:
            self._answer(ref)
            return
        self.pending_refs[ref.stamp_ns] = ref
        self._trim(self.pending_refs, "reference")
        self._try(ref.stamp_ns)

    def on_measurement(self, part: str, data: bytes) -> None:
        """A serialized measurement of the tick of its stamp (stabilized): kept until its reference is in."""
        try:
            stamp_ns, value = parse_measurement_cdr(part, data, self.joint_names)
        except ValueError as exc:
            stamp_ns = _stamp_or_none(data)
            if stamp_ns is not None and self._answered(stamp_ns):
                return
            topic = {"joint_states": topics.JOINT_STATES, "imu": topics.IMU}.get(part) or topics.SIM_ANKLE_WRENCH[part]
            self.reject(f"{topic.name}: {reject_key(exc)}", f"dropping {topic.name} stamped {stamp_ns} ns: {exc}")
            return
        if self._answered(stamp_ns):
            return  # a tick already answered (or passed)
        self.pending_meas.setdefault(stamp_ns, {})[part] = value
        self._trim(self.pending_meas, "measurement")
        self._try(stamp_ns)

    def _answered(self, stamp_ns: int) -> bool:
        """A tick already answered, or older than the last one answered."""
        return stamp_ns in self.sent_commands or bool(self.sent_commands and stamp_ns < next(reversed(self.sent_commands)))

    def _trim(self, buffer: OrderedDict, what: str) -> None:
        while len(buffer) > self.cfg.buffer_size:
            stamp, _ = buffer.popitem(last=False)
            self.reject(f"{what} buffer", f"dropping the {what}s of tick {stamp} ns: no matching "
                                          f"{'measurements' if what == 'reference' else 'reference'} within "
                                          f"{self.cfg.buffer_size} ticks")

    def _try(self, stamp_ns: int) -> None:
        parts = self.pending_meas.get(stamp_ns)
        if stamp_ns not in self.pending_refs or parts is None or len(parts) < 4:
            return
        ref = self.pending_refs.pop(stamp_ns)
        del self.pending_meas[stamp_ns]
        for buffer in (self.pending_refs, self.pending_meas):  # older ticks can no longer be answered in order
            for old in [t for t in buffer if t < stamp_ns]:
                del buffer[old]
        self._answer(ref, sensor_readings(stamp_ns, parts, self.commander.controller.estimator.imu_rot_in_pelvis))

    # -- output --------------------------------------------------------------------------
    def _answer(self, ref, sensors=None) -> None:
        try:
            c = self.commander.compute(ref, sensors)
        except CommandError as exc:
            self.reject(exc.field, f"dropping {topics.GAIT_REFERENCE.name} stamped {ref.stamp_ns} ns: {exc}")
            return
        stamp_ns, res = c.stamp_ns, c.dynamics
        # serialized into templates (archie_interfaces.cdr_template): publish(bytes) skips rclpy's conversion
        cmd = self.cdr["command"].encode(stamp_ns, [*c.q_rad.tolist(), *c.qd_rad_s.tolist(), *c.tau_nm.tolist()])
        self.pub_cmd.publish(cmd)
        self.sent_commands[stamp_ns] = cmd
        while len(self.sent_commands) > self.cfg.buffer_size:
            self.sent_commands.popitem(last=False)
        for i, leg in enumerate(("left", "right")):
            self.pub_wrench[leg].publish(self.cdr[leg].encode(stamp_ns, res.foot_wrench[0, i].tolist()))
        zmp = res.zmp_m[0].tolist()
        if all(map(math.isfinite, zmp)):  # undefined where the ground would have to pull: not published
            self.pub_zmp.publish(self.cdr["zmp"].encode(stamp_ns, zmp))
        self.pub_diag.publish(diagnostic_array_cdr(stamp_ns, "", [self._admissibility_status(ref.phase, res)]))
        if c.estimate is not None:
            self.pub_balance.publish(self.balance_cdr.encode(stamp_ns, c.estimate, c.correction))

    def _admissibility_status(self, phase: str, res) -> tuple:
        """The DiagnosticStatus of one tick's admissibility as (level, name, message, hardware_id,
        [(key, value)]): WARN naming what failed (normal force, ZMP, friction), else OK."""
        margin, fn, fr = float(res.zmp_margin_m[0]), float(res.min_normal_force_n[0]), float(res.friction_ratio[0])
        problems = []
        if not fn > 0:
            problems.append(f"normal force {fn:.4g} N <= 0")
        if not margin >= 0:
            problems.append(f"ZMP {-margin:.4g} m outside the support polygon")
        if not fr <= self.cfg.friction_coefficient:
            problems.append(f"friction ratio {fr:.4g} > mu {self.cfg.friction_coefficient:g}")
        level = DIAG_OK if not problems else DIAG_WARN
        message = "admissible" if not problems else "not admissible: " + "; ".join(problems)
        values = [("zmp_margin_m", repr(margin)), ("min_normal_force_n", repr(fn)), ("friction_ratio", repr(fr)),
                  ("friction_coefficient", repr(self.cfg.friction_coefficient)), ("phase", phase),
                  ("root", str(res.root[0])), ("root_share", repr(float(res.root_share[0]))),
                  ("admissible", str(not problems).lower())]
        return level, "torque_node: admissibility", message, "archie", values


def _stamp_or_none(data: bytes):
    """The header stamp (ns) of a serialized measurement, None if it has none."""
    from struct import error

    from .measurement_cdr import stamp_ns
    try:
        return stamp_ns(data)
    except error:
        return None


def main(args=None) -> int:
    return spin_node(TorqueNode, args)


if __name__ == "__main__":
    sys.exit(main())
