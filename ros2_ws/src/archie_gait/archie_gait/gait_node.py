"""gait_node: publishes the planned walk one control tick at a time (docs/interfaces.md).

Driven by ROS time: with use_sim_time it subscribes to /clock itself and emits the
reference of tick k = floor(t / dt) once, when /clock reaches it; without it a wall timer at
the control period does the same. A /clock equal to the previous one is a lockstep retry
(the simulator re-publishes its clock while it waits for a command): the references of that
tick and the lookahead are sent again, so a message lost before DDS matching cannot stall
the run. Before the start
(autostart or /gait/start) and after the end it publishes the standing reference.
"""
from __future__ import annotations

from archie_interfaces import topics
import sys

from .params import GaitParams

NODE_NAME = "gait_node"
_D = GaitParams()
PARAMS = [
    ("control_rate_hz", 200.0, "control tick rate (Hz); dt = 1/control_rate_hz, tick k stamped k*dt"),
    ("autostart", True, f"start walking at the first tick; else wait for {topics.GAIT_START.name} (std_srvs/Trigger)"),
    ("lookahead_ticks", 0, "publish each reference this many ticks before ROS time reaches it (0..10); "
                           "1 suits a lockstep simulator, which buffers future commands; keep 0 in realtime"),
    ("start_subscribers", 0, "under use_sim_time: the first reference waits until every per-tick topic has this "
                             "many matched subscribers (1 = a recorder: no tick missing from its bag); a "
                             "lockstep simulator re-publishes its clock meanwhile"),
    ("step_lengths_m", list(_D.step_lengths_m), "forward distance of each landing from the previous one (m), one per step"),
    ("n_steps", 0, "if > 0: walk n_steps steps of step_length_m instead of step_lengths_m"),
    ("step_length_m", 0.30, "step length used with n_steps (m)"),
    ("first_swing_leg", _D.first_swing_leg, "leg that swings first: left or right"),
    ("single_support_s", _D.single_support_s, "single-support duration (s), > 0"),
    ("double_support_s", _D.double_support_s, "double-support duration (s), > 0"),
    ("swing_height_m", _D.swing_height_m, "swing-foot lift at mid-swing (m), > 0"),
    ("zmp_heel_to_toe_m", _D.zmp_heel_to_toe_m, "ZMP travel inside the stance sole during single support (m), 0..sole/2"),
    ("walking_com_drop_m", _D.walking_com_drop_m, "CoM lowered by this for walking (m); the cart-table height is standing - drop"),
    ("crouch_s", _D.crouch_s, "duration of lowering at the start and raising at the end (s)"),
    ("initial_stand_s", _D.initial_stand_s, "standing before the first step (s), >= preview_s + crouch_s"),
    ("final_stand_s", _D.final_stand_s, "standing after the closing step (s), > crouch_s"),
    ("preview_s", _D.preview_s, "preview horizon (s), Kajita 2003: 1.6"),
    ("preview_qe", _D.preview_qe, "preview weight on the ZMP error, Kajita 2003: 1"),
    ("preview_r", _D.preview_r, "preview weight on the CoM jerk, Kajita 2003: 1e-6"),
    ("max_reach_ratio", _D.max_reach_ratio, "largest hip-ankle distance / (thigh + shank) allowed, < 1"),
]


def gait_params_from(values: dict, model) -> GaitParams:
    """Validated GaitParams from node parameter values; ValueError naming the parameter."""
    from .params import validate
    rate = values["control_rate_hz"]
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 1.0 <= float(rate) <= 2000.0:
        raise ValueError(f"control_rate_hz: must be in [1, 2000] Hz, got {rate!r}")
    look = values["lookahead_ticks"]
    if isinstance(look, bool) or not isinstance(look, int) or not 0 <= look <= 10:
        raise ValueError(f"lookahead_ticks: must be an integer in [0, 10], got {look!r}")
    for name in ("n_steps", "start_subscribers"):
        v = values[name]
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ValueError(f"{name}: must be an integer >= 0, got {v!r}")
    n_steps = values["n_steps"]
    lengths = tuple(float(v) for v in values["step_lengths_m"])
    if n_steps > 0:
        lengths = (float(values["step_length_m"]),) * n_steps
    kw = {name: values[name] for name, _, _ in PARAMS
          if name not in ("control_rate_hz", "autostart", "lookahead_ticks", "start_subscribers", "step_lengths_m",
                          "n_steps", "step_length_m")}
    params = GaitParams(step_lengths_m=lengths, control_dt_s=round(1e9 / float(rate)) * 1e-9, **kw)
    try:
        validate(params, model)
    except ValueError as exc:
        raise _renamed(exc, n_steps) from None
    return params


def _renamed(exc: ValueError, n_steps: int) -> ValueError:
    """With n_steps > 0 the step list comes from step_length_m: name that parameter."""
    if n_steps > 0 and str(exc).startswith("step_lengths_m"):
        return type(exc)(f"step_length_m (via n_steps): {exc}")
    return exc


def _reference_templates(joint_names) -> dict:
    """CdrTemplates of the per-tick references (docs/interfaces.md): the joint trajectory point
    (positions, velocities, accelerations), the joint reference (positions, velocities; no
    effort), the support phase (one per phase), the upright pelvis pose (position), ZMP and CoM."""
    from archie_interfaces import cdr_template as cdr
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from .planner import PHASES
    n = len(joint_names)
    traj = JointTrajectory(joint_names=list(joint_names), points=[JointTrajectoryPoint(
        positions=[0.0] * n, velocities=[0.0] * n, accelerations=[0.0] * n)])
    js = JointState(name=list(joint_names), position=[0.0] * n, velocity=[0.0] * n)
    pose = PoseStamped()
    pose.header.frame_id = "world"
    pose.pose.orientation.w = 1.0  # pelvis upright (rotation identity in the plan)
    return {
        "trajectory": cdr.CdrTemplate(traj, [(f"points.0.{f}", n) for f in ("positions", "velocities", "accelerations")]),
        "joint_reference": cdr.CdrTemplate(js, [("position", n), ("velocity", n)]),
        "phase": {p: cdr.CdrTemplate(Header(frame_id=p), [], stamp_field="stamp") for p in PHASES},
        "pelvis": cdr.CdrTemplate(pose, [f"pose.position.{c}" for c in "xyz"]),
        "zmp": cdr.point_stamped_template("world"), "com": cdr.point_stamped_template("world")}


def _make_node():
    from rclpy.node import Node
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from archie_description.model import load_model
    from archie_interfaces.ros_common import MatchWatch, declare_from_spec, publisher_for, stamp_to_ns, subscription_for

    from .leg_kinematics import IKError
    from .planner import plan_walk
    from .stream import ReferenceStream


    class GaitNode(Node):
        def __init__(self):
            super().__init__(NODE_NAME)
            values = declare_from_spec(self, PARAMS)
            model = load_model()
            try:
                params = gait_params_from(values, model)
                try:
                    self.plan = plan_walk(model, params)
                except IKError as exc:
                    raise _renamed(exc, values["n_steps"]) from None
            except ValueError as exc:
                self.get_logger().fatal(f"refusing to start: {exc}")
                raise SystemExit(2) from None
            dt_ns = int(round(params.control_dt_s * 1e9))
            self.stream = ReferenceStream(self.plan, dt_ns)
            self.lookahead_ticks = int(values["lookahead_ticks"])
            self.joint_names = list(model.joint_names)
            self.pub_traj = publisher_for(self, topics.GAIT_JOINT_TRAJECTORY)
            self.pub_js = publisher_for(self, topics.GAIT_JOINT_REFERENCE)
            self.pub_phase = publisher_for(self, topics.GAIT_SUPPORT_PHASE)
            self.pub_pelvis = publisher_for(self, topics.GAIT_PELVIS_REFERENCE)
            self.pub_zmp = publisher_for(self, topics.GAIT_ZMP_REFERENCE)
            self.pub_com = publisher_for(self, topics.GAIT_COM_REFERENCE)
            self.pub_state = self.create_publisher(String, topics.GAIT_WALK_STATE.name, topics.GAIT_WALK_STATE.publisher_qos())
            self.cdr = _reference_templates(self.joint_names)
            self.create_service(Trigger, topics.GAIT_START.name, self._on_start)
            self._tick_pubs = [self.pub_traj, self.pub_js, self.pub_phase, self.pub_pelvis, self.pub_zmp, self.pub_com]
            self.match_watch = MatchWatch(self, self._tick_pubs)
            self.state = None
            self._publish_state("standing")
            if values["autostart"]:
                self.stream.request_start()
            self.start_subscribers = int(values["start_subscribers"])
            self._matched, self._waiting_logged = self.start_subscribers == 0, False
            self.sim_time = bool(self.get_parameter("use_sim_time").value)
            self._last_clock_ns = None
            self.resent = 0
            if self.sim_time:
                subscription_for(self, topics.CLOCK, self._on_clock)
            else:
                self.create_timer(dt_ns * 1e-9, lambda: self._on_time(self.get_clock().now().nanoseconds))
            self.get_logger().info(
                f"planned {len(self.plan.footsteps) - 1} steps + closing step, {self.plan.duration_s:.2f} s at "
                f"{1e9 / dt_ns:.1f} Hz ({'sim' if self.sim_time else 'wall'} time); "
                f"{'autostart' if values['autostart'] else 'waiting for ' + topics.GAIT_START.name}")

        def _on_start(self, request, response):
            response.success, response.message = self.stream.request_start()
            self.get_logger().info(f"{topics.GAIT_START.name}: {response.message}")
            return response

        def _publish_state(self, state: str):
            if state != self.state:
                self.state = state
                self.pub_state.publish(String(data=state))
                self.get_logger().info(f"walk state: {state}")

        def _subscribers_matched(self) -> bool:
            """True once every per-tick publisher has start_subscribers matched subscriptions."""
            if not self._matched:
                self._matched = all(p.get_subscription_count() >= self.start_subscribers for p in self._tick_pubs)
            return self._matched

        def _on_clock(self, msg):
            now_ns = stamp_to_ns(msg.clock)
            if not self._subscribers_matched():  # nothing sent: the simulator's re-published /clock asks again
                if not self._waiting_logged:
                    self._waiting_logged = True
                    self.get_logger().info(f"{topics.CLOCK.name} at {now_ns * 1e-9:.3f} s: waiting for {self.start_subscribers} "
                                           f"matched subscriber(s) of every reference topic before the first")
                return
            if now_ns == self._last_clock_ns:
                refs = self.stream.resend(now_ns, self.lookahead_ticks)
                if refs:
                    self.resent += len(refs)
                    self.get_logger().info(f"{topics.CLOCK.name} re-published at {now_ns * 1e-9:.3f} s (lockstep retry): "
                                           f"re-sending ticks {refs[0].tick}..{refs[-1].tick}")
                for ref in refs:
                    self._publish_reference(ref)
                return
            self._last_clock_ns = now_ns
            self._on_time(now_ns)

        def _on_time(self, now_ns: int):
            for ref in self.stream.on_time_ahead(now_ns, self.lookahead_ticks):
                self._publish_reference(ref)

        def _publish_reference(self, ref):
            # serialized into templates (archie_interfaces.cdr_template): publish(bytes) skips rclpy's conversion
            self._publish_state(ref.state)
            t, c = ref.stamp_ns, self.cdr
            self.pub_phase.publish(c["phase"][ref.phase].encode(t))
            self.pub_pelvis.publish(c["pelvis"].encode(t, ref.pelvis_in_world[:3, 3].tolist()))
            # The torque node's three inputs go first (they gate the lockstep tick), then the rest.
            q, qd = ref.q_rad.tolist(), ref.qd_rad_s.tolist()
            self.pub_traj.publish(c["trajectory"].encode(t, [*q, *qd, *ref.qdd_rad_s2.tolist()]))
            self.pub_zmp.publish(c["zmp"].encode(t, ref.zmp_in_world_m.tolist()))
            self.pub_com.publish(c["com"].encode(t, ref.com_in_world_m.tolist()))
            self.pub_js.publish(c["joint_reference"].encode(t, [*q, *qd]))

    return GaitNode()


def main(args=None) -> int:
    from archie_interfaces.ros_common import spin_node
    sys.exit(spin_node(_make_node, args))


if __name__ == "__main__":
    main()
