"""archie_msgs/GaitReference: one control tick of the planned walk in one message
(gait_node -> torque_node and the recorder; docs/interfaces.md).

`register_archie_types(store)` adds the suite's own message types (from their installed .msg
definitions) to a rosbags typestore: the CDR templates serialize with one, the bag writer
registers its connections (definition, RIHS01 hash) with one. `GaitReferenceCodec` writes a
tick as serialized CDR (keyword arguments, one template per support phase) and checks and
reorders a received message into plain values.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from archie_description.frames import pose_to_matrix

from .msg_store import msg_file
from .plausibility import (MAX_POSITION_M, PELVIS_MAX_ACCELERATION, PELVIS_MAX_VELOCITY, InputError, JointBounds,
                           check_range, check_stamp)
from .vocabulary import PHASES, WORLD_FRAME

GAIT_REFERENCE_TYPE = "archie_msgs/msg/GaitReference"
BALANCE_STATE_TYPE = "archie_msgs/msg/BalanceState"
ARCHIE_TYPES = (GAIT_REFERENCE_TYPE, BALANCE_STATE_TYPE)  # every message type of archie_msgs
# support_phase values: PHASE_DOUBLE_SUPPORT=0, PHASE_LEFT_STANCE=1, PHASE_RIGHT_STANCE=2 (the order of PHASES)
PHASE_CODE = {p: i for i, p in enumerate(PHASES)}


def gait_reference_msgdef() -> str:
    """The text of the installed GaitReference.msg."""
    return msg_file("archie_msgs", "GaitReference").read_text()


def register_archie_types(store):
    """Register the suite's message types (ARCHIE_TYPES, from their installed .msg files) in a
    rosbags typestore (once each; types the store has are left as they are). Returns the store."""
    from rosbags.typesys import get_types_from_msg
    for typename in ARCHIE_TYPES:
        if typename not in store.fielddefs:
            package, _, name = typename.split("/")
            store.register(get_types_from_msg(msg_file(package, name).read_text(), typename))
    return store


@dataclass(frozen=True)
class DecodedReference:
    """A received GaitReference in plain values (model joint order, SI, world frame)."""

    stamp_ns: int
    phase: str
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray | None       # None: the message carries no accelerations
    pelvis_in_world: np.ndarray  # 4x4
    pelvis_vel: np.ndarray       # (6,) linear, angular
    pelvis_acc: np.ndarray       # (6,)
    com: np.ndarray
    zmp: np.ndarray


class GaitReferenceCodec:
    """GaitReference as serialized CDR for `joint_names` (model order), and its decoding."""

    def __init__(self, joint_names):
        from archie_msgs.msg import GaitReference

        from .cdr_template import CdrTemplate
        self.joint_names = list(joint_names)
        n = len(self.joint_names)
        floats = [("position", n), ("velocity", n), ("acceleration", n),
                  *(f"pelvis_pose.position.{c}" for c in "xyz"), *(f"pelvis_twist.linear.{c}" for c in "xyz"),
                  *(f"pelvis_accel.linear.{c}" for c in "xyz"), *(f"com.{c}" for c in "xyz"),
                  *(f"zmp.{c}" for c in "xyz")]
        self.templates = {}
        for phase, code in PHASE_CODE.items():
            msg = GaitReference(support_phase=code, joint_names=self.joint_names, position=[0.0] * n,
                                velocity=[0.0] * n, acceleration=[0.0] * n)
            msg.header.frame_id = WORLD_FRAME
            msg.pelvis_pose.orientation.w = 1.0  # the plan's pelvis is upright; angular rates zero
            self.templates[phase] = CdrTemplate(msg, floats)

    def encode(self, stamp_ns: int, phase: str, q, qd, qdd, pelvis_xyz, pelvis_vel, pelvis_acc, com, zmp) -> bytes:
        """One tick as CDR bytes (publish(bytes)): phase one of PHASES; q, qd, qdd in model
        order; pelvis position, linear velocity and acceleration, CoM and ZMP in world."""
        values = [*map(float, q), *map(float, qd), *map(float, qdd), *map(float, pelvis_xyz),
                  *map(float, pelvis_vel), *map(float, pelvis_acc), *map(float, com), *map(float, zmp)]
        return self.templates[phase].encode(stamp_ns, values)

    def decode(self, msg, joint_names=None, bounds: JointBounds | None = None, now_ns: int = 0,
               max_stamp_offset_s: float = 0.0) -> DecodedReference:
        """Checked plain values of a received GaitReference (rclpy message), joints reordered
        into `joint_names` (default: the codec's). InputError (a ValueError; `.field` names
        the field) on: unknown phase, joint names or counts, non-finite values, non-unit
        quaternion, frame; with `bounds` (plausibility.JointBounds) positions, velocities and
        accelerations outside the model's limits, pelvis motion and positions beyond the
        plausibility module's bounds; with `max_stamp_offset_s` > 0 a stamp that far from
        `now_ns` (the node's clock; unchecked while it is 0)."""
        from .ros_common import reorder_joints
        from .stamps import from_time_msg
        names = self.joint_names if joint_names is None else list(joint_names)
        stamp = from_time_msg(msg.header.stamp)
        check_stamp("header.stamp", stamp, now_ns, max_stamp_offset_s)
        if msg.header.frame_id not in (WORLD_FRAME, ""):
            raise InputError("header.frame_id", f"frame_id {msg.header.frame_id!r}, expected {WORLD_FRAME!r}")
        code = int(msg.support_phase)
        if not 0 <= code < len(PHASES):
            raise InputError("support_phase", f"unknown support_phase {code}; expected 0..{len(PHASES) - 1} "
                                              f"({', '.join(PHASES)})")

        def joints(field, values):
            try:
                return reorder_joints(msg.joint_names, values, names, field)
            except ValueError as exc:
                raise InputError("joint_names" if "names" in str(exc) else field, str(exc)) from None
        q = joints("position", msg.position)
        qd = joints("velocity", msg.velocity)
        qdd = joints("acceleration", msg.acceleration) if len(msg.acceleration) else None
        if bounds is not None:
            bounds.position(q)
            bounds.velocity(qd)
            if qdd is not None:
                bounds.acceleration(qdd)
        tw, ac = msg.pelvis_twist, msg.pelvis_accel
        vel = check_range("pelvis_twist", [tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y,
                                           tw.angular.z], -PELVIS_MAX_VELOCITY, PELVIS_MAX_VELOCITY)
        acc = check_range("pelvis_accel", [ac.linear.x, ac.linear.y, ac.linear.z, ac.angular.x, ac.angular.y,
                                           ac.angular.z], -PELVIS_MAX_ACCELERATION, PELVIS_MAX_ACCELERATION)
        com = check_range("com", [msg.com.x, msg.com.y, msg.com.z], -MAX_POSITION_M, MAX_POSITION_M)
        p = msg.pelvis_pose.position
        check_range("pelvis_pose.position", [p.x, p.y, p.z], -MAX_POSITION_M, MAX_POSITION_M)
        try:
            pelvis = pose_to_matrix(msg.pelvis_pose)
        except ValueError as exc:
            raise InputError("pelvis_pose.orientation", f"pelvis_pose: {exc}") from None
        zmp = np.array([msg.zmp.x, msg.zmp.y, msg.zmp.z], dtype=float)  # NaN allowed: not an input of the dynamics
        return DecodedReference(stamp, PHASES[code], q, qd, qdd, pelvis, vel, acc, com, zmp)
