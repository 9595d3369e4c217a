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

from archie_interfaces.parameters import Param
from archie_interfaces.parameters import validate as validate_spec

from .params import GaitParams

NODE_NAME = "gait_node"
_D = GaitParams()
SPEC = (
    Param("control_rate_hz", 200.0, "control tick rate (Hz); dt = 1/control_rate_hz, tick k stamped k*dt",
          bounds=(1.0, 2000.0)),
    Param("autostart", True, f"start walking at the first tick; else wait for {topics.GAIT_START.name} (std_srvs/Trigger)"),
    Param("lookahead_ticks", 0, "publish each reference this many ticks before ROS time reaches it; "
                                "1 suits a lockstep simulator, which buffers future commands; keep 0 in realtime",
          bounds=(0, 10)),
    Param("start_subscribers", 0, "under use_sim_time: the first reference waits until every per-tick topic has this "
                                  "many matched subscribers (1 = a recorder: no tick missing from its bag); a "
                                  "lockstep simulator re-publishes its clock meanwhile", bounds=(0, 100)),
    Param("step_lengths_m", list(_D.step_lengths_m), "forward distance of each landing from the previous one (m), "
          "one per step; at most 100 steps (the plan is held in memory)", bounds=(0.0, None), exclusive=(True, False),
          length=(1, 100)),
    Param("n_steps", 0, "if > 0: walk n_steps steps of step_length_m instead of step_lengths_m; at most 100 "
                        "(the plan is held in memory)", bounds=(0, 100)),
    Param("step_length_m", 0.30, "step length used with n_steps (m)", bounds=(0.0, None), exclusive=(True, False)),
    Param("first_swing_leg", _D.first_swing_leg, "leg that swings first", choices=("left", "right")),
    Param("single_support_s", _D.single_support_s, "single-support duration (s), at most 5 per step",
          bounds=(0.0, 5.0), exclusive=(True, False)),
    Param("double_support_s", _D.double_support_s, "double-support duration (s), at most 5 per step",
          bounds=(0.0, 5.0), exclusive=(True, False)),
    Param("swing_height_m", _D.swing_height_m, "swing-foot lift at mid-swing (m); at most half the hip height",
          bounds=(0.0, 1.0), exclusive=(True, False)),
    Param("zmp_heel_to_toe_m", _D.zmp_heel_to_toe_m, "ZMP travel inside the stance sole during single support (m), "
                                                    "at most half the sole length", bounds=(0.0, 1.0)),
    Param("walking_com_drop_m", _D.walking_com_drop_m, "CoM lowered by this for walking (m); the cart-table height is "
                                                      "standing - drop; at most a quarter of the hip height",
          bounds=(0.0, 1.0)),
    Param("crouch_s", _D.crouch_s, "duration of lowering at the start and raising at the end (s)",
          bounds=(0.0, 10.0), exclusive=(True, False)),
    Param("initial_stand_s", _D.initial_stand_s, "standing before the first step (s), >= preview_s + crouch_s",
          bounds=(0.0, 30.0), exclusive=(True, False)),
    Param("final_stand_s", _D.final_stand_s, "standing after the closing step (s), > crouch_s",
          bounds=(0.0, 30.0), exclusive=(True, False)),
    Param("preview_s", _D.preview_s, "preview horizon (s), Kajita 2003: 1.6", bounds=(0.0, 5.0), exclusive=(True, False)),
    Param("preview_qe", _D.preview_qe, "preview weight on the ZMP error, Kajita 2003: 1",
          bounds=(0.0, None), exclusive=(True, False)),
    Param("preview_r", _D.preview_r, "preview weight on the CoM jerk, Kajita 2003: 1e-6",
          bounds=(0.0, None), exclusive=(True, False)),
    Param("max_reach_ratio", _D.max_reach_ratio, "largest hip-ankle distance / (thigh + shank) allowed; a straight "
                                                "knee is singular", bounds=(0.0, 1.0), exclusive=(True, True)),
)


def control_dt_s(rate_hz: float) -> float:
    """The control period (s) of control_rate_hz: whole nanoseconds, as the ticks' stamps."""
    return round(1e9 / float(rate_hz)) * 1e-9


def gait_params_from(values: dict, model) -> GaitParams:
    """Validated GaitParams from node parameter values (SPEC's rules, then the plan's
    model-dependent ones: archie_gait.params.validate); ValueError naming the parameter."""
    from .params import validate
    values = validate_spec(SPEC, values)  # types and ranges (declare did so already in the node)
    rate = values["control_rate_hz"]
    n_steps = values["n_steps"]
    lengths = tuple(float(v) for v in values["step_lengths_m"])
    if n_steps > 0:
        lengths = (float(values["step_length_m"]),) * n_steps
    kw = {p.name: values[p.name] for p in SPEC
          if p.name not in ("control_rate_hz", "autostart", "lookahead_ticks", "start_subscribers", "step_lengths_m",
                          "n_steps", "step_length_m")}
    params = GaitParams(step_lengths_m=lengths, control_dt_s=control_dt_s(rate), **kw)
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


def _reference_templates(joint_names):
    """The per-tick reference's codec (archie_interfaces.gait_reference): one GaitReference CDR
    template per support phase, filled with the joints, the pelvis pose, twist and accel, CoM
    and ZMP of a tick."""
    from archie_interfaces.gait_reference import GaitReferenceCodec
    return GaitReferenceCodec(joint_names)


def _make_node(plan_worker=None):
    """The GaitNode; `plan_worker`: the PlanWorker that plans its walk (None: planned in the
    process, for the default model)."""
    from rclpy.node import Node
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from archie_description.model import load_model
    from archie_interfaces.parameters import declare
    from archie_interfaces.ros_common import MatchWatch, publisher_for, subscription_for
    from archie_interfaces.stamps import from_time_msg

    from .plan_worker import PlanWorker
    from .stream import ReferenceStream


    class GaitNode(Node):
        def __init__(self):
            super().__init__(NODE_NAME)
            values = declare(self, SPEC)
            # The publishers and the service first, then the reference templates, then the wait
            # for the plan (archie_gait.plan_worker): discovery and matching with the other
            # nodes, in Fast DDS's own threads, go on meanwhile. The /clock subscription last:
            # the simulator's start gate counts it, so tick 0 still comes only once the plan is
            # there (no /clock queued meanwhile, no lockstep retry). No callback runs before the
            # constructor has returned.
            dt_ns = int(round(control_dt_s(values["control_rate_hz"]) * 1e9))
            self.lookahead_ticks = int(values["lookahead_ticks"])
            self.pub_ref = publisher_for(self, topics.GAIT_REFERENCE)
            self.pub_state = self.create_publisher(String, topics.GAIT_WALK_STATE.name, topics.GAIT_WALK_STATE.publisher_qos())
            self.create_service(Trigger, topics.GAIT_START.name, self._on_start)
            self._tick_pubs = [self.pub_ref]
            self.match_watch = MatchWatch(self, self._tick_pubs)
            self.state = None
            self.start_subscribers = int(values["start_subscribers"])
            self._matched, self._waiting_logged = self.start_subscribers == 0, False
            self.sim_time = bool(self.get_parameter("use_sim_time").value)
            self._last_clock_ns = None
            self.resent = 0
            worker = plan_worker or PlanWorker(load_model(), enabled=False)
            self.joint_names = list(worker.model.joint_names)
            self.cdr = _reference_templates(self.joint_names)  # while the worker plans
            self.plan = self._plan(worker, values)
            self.stream = ReferenceStream(self.plan, dt_ns)
            self._publish_state("standing")
            if values["autostart"]:
                self.stream.request_start()
            if self.sim_time:
                subscription_for(self, topics.CLOCK, self._on_clock)
            else:
                self.create_timer(dt_ns * 1e-9, lambda: self._on_time(self.get_clock().now().nanoseconds))
            self.get_logger().info(
                f"planned {len(self.plan.footsteps) - 1} steps + closing step, {self.plan.duration_s:.2f} s at "
                f"{1e9 / dt_ns:.1f} Hz ({'sim' if self.sim_time else 'wall'} time); "
                f"{'autostart' if values['autostart'] else 'waiting for ' + topics.GAIT_START.name}")

        def _plan(self, worker, values: dict):
            """The WalkPlan of the parameter values (by `worker`, a PlanWorker); a refusal (a bad
            parameter, an unreachable step) is logged and ends the node with exit status 2."""
            try:
                return worker.plan(values)
            except ValueError as exc:
                self.get_logger().fatal(f"refusing to start: {exc}")
                raise SystemExit(2) from None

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
            now_ns = from_time_msg(msg.clock)
            if not self._subscribers_matched():  # nothing sent: the simulator's re-published /clock asks again
                if not self._waiting_logged:
                    self._waiting_logged = True
                    self.get_logger().info(f"{topics.CLOCK.name} at {now_ns * 1e-9:.3f} s: waiting for {self.start_subscribers} "
                                           f"matched subscriber(s) of {topics.GAIT_REFERENCE.name} before the first")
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
            skipped = self.stream.skipped_ticks
            refs = self.stream.on_time_ahead(now_ns, self.lookahead_ticks)
            if self.stream.skipped_ticks != skipped:
                self.get_logger().warning(
                    f"clock jumped to {now_ns * 1e-9:.3f} s, {self.stream.skipped_ticks - skipped} ticks past the last "
                    "reference: continuing from the reached tick (the ticks in between are not sent)")
            for ref in refs:
                self._publish_reference(ref)

        def _publish_reference(self, ref):
            # serialized into a template (archie_interfaces.gait_reference): publish(bytes) skips rclpy's conversion
            self._publish_state(ref.state)
            self.pub_ref.publish(self.cdr.encode(
                ref.stamp_ns, ref.phase, q=ref.q_rad, qd=ref.qd_rad_s, qdd=ref.qdd_rad_s2,
                pelvis_xyz=ref.pelvis_in_world[:3, 3], pelvis_vel=ref.pelvis_vel_in_world_m_s,
                pelvis_acc=ref.pelvis_acc_in_world_m_s2, com=ref.com_in_world_m, zmp=ref.zmp_in_world_m))

    return GaitNode()


def main(args=None) -> int:
    from archie_interfaces.ros_common import spin_node

    from .plan_worker import PlanWorker
    argv = list(args if args is not None else sys.argv)
    if {"-h", "--help"} & set(argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]):
        worker = PlanWorker(enabled=False)  # --help starts nothing
    else:
        # numpy and the model first (the node needs them too), then the fork: the planner's
        # imports and the plan run in the child beside rclpy's start here
        from archie_description.model import load_model
        worker = PlanWorker(load_model())
    try:
        code = spin_node(lambda: _make_node(worker), argv)
    finally:
        worker.close()
    sys.exit(code)


if __name__ == "__main__":
    main()
