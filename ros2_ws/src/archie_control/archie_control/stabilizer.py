"""The balance stabilizer (ROS-free): corrects one tick of the plan with the estimated state.

Equations (docs/control.md gives the derivation and the sources):
0. CoM offset: the model's CoM may be off the robot's (masses, a trunk CoM off its table value).
   In the linear inverted pendulum p = c - c''/omega0^2, so d = p_measured - c + c''_ref/omega0^2
   is the offset; it is low-passed (d' = (that - d) / com_offset_filter_s, bounded) and added to
   the estimated CoM and DCM below (the HRP-2 stabilizer's CoM-offset estimation in spirit).
1. DCM feedback (Englsberger et al. 2015, eq. 17; Caron et al. 2019, eq. 9): with the DCM
   xi = c + d + c'/omega0 of the estimate and xi_ref = c_ref + c'_ref/omega0 of the plan,
       p_d = p_ref + k_dcm (xi - xi_ref) + k_i int (xi - xi_ref) dt,
   k_dcm = 1 + k/omega0 > 1 makes the DCM error decay as exp(-k t) under the linear inverted
   pendulum xi' = omega0 (xi - p); p_d is clamped into the support polygon shrunk by zmp_margin_m.
2. ZMP distribution (Kajita et al. 2010, sec. III-B): each contact foot gets the point of its
   sole (shrunk) nearest p_d as its desired centre of pressure; the desired moments at the sole
   origin are M_x = y F_z, M_y = -x F_z with the sensed F_z of that foot.
3. Foot damping control (Kajita et al. 2010, eq. 15-16; Caron et al. 2019, eq. 12): per contact
   ankle, the pitch and roll references get an offset theta with
       theta' = (M_sensed - M_desired) / D - theta / T,
   so the ankle yields until the sensed ground moment equals the desired one (the foot lies flat
   on an unknown slope: desired moment reached means the sole is loaded as planned), and returns
   to the plan with time constant T when the foot is in the air.
4. Foot force difference control (Kajita et al. 2010, eq. 19-20), see `_force_difference`; the
   desired force split is the one of the ZMP distribution (eq. 2: p_d = s cop_R + (1 - s) cop_L with
   the feet's desired CoPs, so p_d inside one sole puts all the load on it). Ground search: a foot the
   plan has on the ground that senses no load is lowered at ground_search_m_s (an unknown step down).
5. Pelvis attitude: hip offsets = attitude_gain * (the sensed tilt, low-passed with
   attitude_lowpass_s): a slow lean is corrected; a fast oscillation (late commands) is not fed back.
6. Swing foot tracking (`_swing_ik`): the plan relative to the stance sole as it is; at lift-off the
   swing sole's offset from that (uneven ground) is kept and decays with swing_offset_return_s; a
   swing foot that touches down early (higher ground) is not driven deeper than where it is.
7. Landing offset: at landing the support leg keeps the height the swing gave its foot (relative to
   the plan, pelvis frame), decaying with landing_offset_return_s, so the change of law does not
   push the foot into the ground or lift it off (slopes, steps).
8. The feedforward's support phase follows the sensed contacts (both feet loaded: double support;
   one: its single support; none: the plan's), so the Newton-Euler recursion never loads a foot in
   the air nor leaves a landed foot unloaded (support_phase of the Correction).
9. Load scale: s = low-pass over load_scale_filter_s of the sensed normal forces' sum over the
   model's weight above the F/T sensors (bounded 0.5..1.5, updated while a foot is loaded). The
   Newton-Euler torques are linear in the masses and inertias, so with all of them off by one factor
   the robot's torques are s times the model's (load_scale of the Correction; 0 = off).
The corrected joint reference (q, qd) goes to the Newton-Euler feedforward and the servos.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from archie_description.model import LEGS
from archie_gait.leg_kinematics import leg_geometry

from .estimator import Estimate


@dataclass(frozen=True)
class StabilizerGains:
    """Gains of the stabilizer (SI); params.py declares them as node parameters."""

    dcm_k_per_s: float = 3.0            # k of k_dcm = 1 + k / omega0 (1/s)
    dcm_integral_per_s: float = 0.0     # k_i (1/s)
    com_offset_filter_s: float = 1.0    # time constant of the CoM offset estimate (s); 0 = off
    com_offset_max_m: float = 0.05      # its bound (m)
    zmp_margin_m: float = 0.01          # p_d stays this far inside the soles (m)
    ankle_damping_nms_per_rad: float = 4.0    # D (N m s/rad): 2 oscillates tick to tick with the servo's 200 N m/rad
    ankle_return_s: float = 0.5         # T of a foot in the air (s)
    ankle_return_stance_s: float = 5.0  # T of a foot on the ground (s): long, so it stays on a slope
    ankle_max_offset_rad: float = 0.15  # |theta| bound (rad)
    attitude_gain: float = 1.0          # hip offset per rad of pelvis tilt (rad/rad)
    attitude_rate_gain_s: float = 0.0   # hip offset per rad/s of pelvis tilt rate (s)
    attitude_max_offset_rad: float = 0.2
    attitude_lowpass_s: float = 0.3     # the tilt the hip offsets answer is low-passed with this (s); 0 = as sensed
    force_diff_gain_m_per_ns: float = 1.5e-3  # foot force difference control: leg length rate per N of error
    force_diff_return_s: float = 1.0    # ... its return to the plan's leg lengths (s)
    force_diff_share_from_cop: bool = True  # the desired force split from the feet's desired CoPs (eq. 4)
    force_diff_max_m: float = 0.05      # |Delta z| bound (m)
    ground_search_m_s: float = 0.1      # a foot the plan has on the ground but unloaded is lowered at this speed (m/s)
    swing_on_stance_plane: bool = True  # the swing target turned by the stance sole's tilt (slopes)
    swing_tracking: bool = True         # the swing foot follows the plan relative to the stance sole as it is
    swing_offset_return_s: float = 0.1  # the swing sole starts where it lifted off; the offset decays (s); 0 = off
    landing_offset_return_s: float = 1.0  # a landed leg keeps its foot's height; the offset decays (s); 0 = off
    sensed_support_phase: bool = True  # the feedforward's support phase from the sensed contacts (eq. 8)
    load_scale_filter_s: float = 0.5    # time constant of the load scale estimate (s); 0 = off (eq. 9)
    blend_s: float = 0.05               # a change of law (swing <-> support) fades in with this time constant (s)


@dataclass(frozen=True)
class Correction:
    """What the stabilizer changed at one tick (model joint order, world frame)."""

    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    zmp_desired_in_world_m: np.ndarray
    dcm_ref_in_world_m: np.ndarray
    dcm_error_m: np.ndarray
    ankle_offset_rad: dict   # leg -> (pitch, roll)
    hip_offset_rad: tuple    # (pitch, roll) of both hips
    support_phase: str       # the phase the feedforward is computed for (eq. 8)
    load_scale: float        # the feedforward torques' factor (eq. 9)


def _clamp_to_sole(point_xy, sole_pos, sole_rot, length_m, width_m, margin_m):
    """The point of the sole rectangle (shrunk by margin) nearest point_xy, in world xy, and in the sole frame."""
    local = sole_rot[:2, :2].T @ (np.asarray(point_xy) - sole_pos[:2])
    hl, hw = max(length_m / 2 - margin_m, 0.0), max(width_m / 2 - margin_m, 0.0)
    local = np.array([min(max(local[0], -hl), hl), min(max(local[1], -hw), hw)])
    return sole_pos[:2] + sole_rot[:2, :2] @ local, local


SWING_OF = {"left_stance": "right", "right_stance": "left"}
LOAD_SCALE_BOUNDS = (0.5, 1.5)


def _mass_below_kg(model, link: str) -> float:
    """The mass of `link` and every link after it in the kinematic tree (kg)."""
    return model.bodies[link].mass_kg + sum(_mass_below_kg(model, j.child) for j in model.joints if j.parent == link)


def sensed_weight_n(model) -> float:
    """The model's weight above the ankle F/T sensors (N): what the feet's normal forces sum to
    standing still (the feet below the sensors are not weighed)."""
    feet = sum(_mass_below_kg(model, model.joints[model.joint_index(f"{leg}_ankle_roll")].child) for leg in LEGS)
    return (model.total_mass_kg - feet) * float(model.gravity_m_s2)


def _pitch_roll(rot) -> np.ndarray:
    """(pitch about y, roll about x) of a rotation's z axis tilt (rad)."""
    return np.array([math.atan2(-rot[2, 0], rot[2, 2]), math.atan2(rot[2, 1], rot[2, 2])])


class Stabilizer:
    """DCM feedback, ZMP distribution, foot damping, pelvis attitude and swing-foot tracking on the
    plan's reference; one per run."""

    def __init__(self, model, gains: StabilizerGains | None = None):
        self.model = model
        self.gains = gains or StabilizerGains()
        self.sole = (model.sole_length_m, model.sole_width_m)
        self.ankle_index = {leg: (model.joint_index(f"{leg}_ankle_pitch"), model.joint_index(f"{leg}_ankle_roll"))
                            for leg in LEGS}
        self.hip_index = {leg: (model.joint_index(f"{leg}_hip_pitch"), model.joint_index(f"{leg}_hip_roll"))
                          for leg in LEGS}
        self.geometry = {leg: leg_geometry(model, leg) for leg in LEGS}
        self.leg_index = {leg: np.array(self.geometry[leg].joint_indices) for leg in LEGS}
        self.ankle_above_sole_m = np.array([0.0, 0.0, model.ankle_height_m])
        self.sensed_weight_n = sensed_weight_n(model)
        self.reset()

    def reset(self) -> None:
        self.theta = {leg: np.zeros(2) for leg in LEGS}
        self.prev_com_ref = None
        self.prev_ns = None
        self.dcm_integral = np.zeros(2)
        self.com_offset = np.zeros(2)
        self.prev_com_vel_ref = None
        self.swinging = {leg: False for leg in LEGS}
        self.touched_down = {leg: True for leg in LEGS}  # sensed in contact since its last swing
        self.dz = 0.0  # foot force difference control: left sole up by dz/2, right down by dz/2 (pelvis z)
        self.blend = {leg: np.zeros(5) for leg in LEGS}   # decaying joint offset after a change of law
        self.prev_q = None
        self.swing_offset = {leg: np.zeros(3) for leg in LEGS}
        self.landing_height_m = {leg: 0.0 for leg in LEGS}
        self.leg_dz = {leg: 0.0 for leg in LEGS}
        self.tilt_lp = np.zeros(2)
        self.load_scale = 1.0   # a support leg's sole raised by this in the pelvis frame (m)

    def _dcm(self, dt, com_ref, zmp_ref, est):
        g = self.gains
        com_vel_ref = np.zeros(3) if self.prev_com_ref is None or dt <= 0 else (com_ref - self.prev_com_ref) / dt
        com_acc_ref = (np.zeros(3) if self.prev_com_vel_ref is None or dt <= 0
                       else (com_vel_ref - self.prev_com_vel_ref) / dt)
        self.prev_com_ref, self.prev_com_vel_ref = com_ref, com_vel_ref
        w0 = est.omega0_rad_s
        if g.com_offset_filter_s > 0 and dt > 0 and np.all(np.isfinite(est.zmp_in_world_m)):
            seen = est.zmp_in_world_m[:2] - est.com_in_world_m[:2] + com_acc_ref[:2] / w0 ** 2
            self.com_offset = np.clip(self.com_offset + min(dt / g.com_offset_filter_s, 1.0) * (seen - self.com_offset),
                                      -g.com_offset_max_m, g.com_offset_max_m)
        dcm_ref = com_ref + com_vel_ref / w0
        err = est.dcm_in_world_m[:2] + self.com_offset - dcm_ref[:2]
        self.dcm_integral += err * dt
        p_d = zmp_ref[:2] + (1.0 + g.dcm_k_per_s / w0) * err + g.dcm_integral_per_s * self.dcm_integral
        return p_d, dcm_ref, err

    def _foot_damping(self, dt, p_d, est, q, qd):
        """Equations 2 and 3 (module docstring) on every contact foot; returns the desired ZMP
        clamped into the support (one contact foot: its sole)."""
        g = self.gains
        contacts = [leg for leg in LEGS if est.contact[leg]]
        length, width = self.sole
        cops = {leg: _clamp_to_sole(p_d, est.sole_pos_in_world_m[leg], est.sole_rot_in_world[leg], length, width,
                                    g.zmp_margin_m) for leg in contacts}
        if len(contacts) == 1:
            p_d = cops[contacts[0]][0]
        for leg in LEGS:
            th = self.theta[leg]
            if leg in cops:
                fz = est.normal_force_n[leg]
                local = cops[leg][1]
                m_des = np.array([-local[0] * fz, local[1] * fz])  # (M_y, M_x) desired at the sole origin
                w = est.ankle_wrench[leg]
                rate = (np.array([w[4], w[3]]) - m_des) / g.ankle_damping_nms_per_rad - th / g.ankle_return_stance_s
            else:
                rate = -th / g.ankle_return_s
            th_new = np.clip(th + rate * dt, -g.ankle_max_offset_rad, g.ankle_max_offset_rad)
            rate = (th_new - th) / dt if dt > 0 else np.zeros(2)
            self.theta[leg] = th_new
            ip, ir = self.ankle_index[leg]
            q[ip] += th_new[0]
            q[ir] += th_new[1]
            qd[ip] += rate[0]
            qd[ir] += rate[1]
        return p_d

    def _force_difference(self, dt, ref, plan_soles, p_d, est, q):
        """Foot force difference control (Kajita et al. 2010, eq. 19-20): in double support the
        difference of the sensed normal forces F_L - F_R follows the one the desired ZMP asks for,
        (1 - 2 s)(F_L + F_R) with s the desired ZMP's place between the soles (0 left, 1 right), by
        changing the legs' lengths: dz' = K ((F_L - F_R) - desired) - dz / T, the left sole raised by
        dz/2 and the right lowered by dz/2 (pelvis z; the analytic leg IK). So a foot on unknown
        higher or lower ground is loaded as planned. In single support dz returns to 0. Each support
        leg's sole is also raised by its landing offset (equation 7); the ground search lowers the
        offset of a foot not yet down while the other carries the robot."""
        g = self.gains
        fl, fr = est.normal_force_n["left"], est.normal_force_n["right"]
        rate = -self.dz / g.force_diff_return_s
        if ref.phase == "double_support":
            if g.force_diff_share_from_cop:  # the desired CoPs of the ZMP distribution (p_d in a sole: all on it)
                length, width = self.sole
                a, b = (_clamp_to_sole(p_d, est.sole_pos_in_world_m[leg], est.sole_rot_in_world[leg], length, width,
                                       g.zmp_margin_m)[0] for leg in LEGS)
            else:
                a, b = plan_soles["left"][:2], plan_soles["right"][:2]
            ab = b - a
            share = min(max(float((p_d - a) @ ab) / max(float(ab @ ab), 1e-9), 0.0), 1.0)
            total = max(fl, 0.0) + max(fr, 0.0)
            searching = [leg for leg in LEGS if not self.touched_down[leg]]
            if g.ground_search_m_s > 0 and len(searching) == 1 and est.contact[SWING_OF[f"{searching[0]}_stance"]]:
                # ground search: only the foot not yet down is lowered (the loaded leg keeps its length)
                leg = searching[0]
                self.leg_dz[leg] = max(self.leg_dz[leg] - g.ground_search_m_s * dt, -g.force_diff_max_m)
            else:
                rate += g.force_diff_gain_m_per_ns * ((max(fl, 0.0) - max(fr, 0.0)) - (1.0 - 2.0 * share) * total)
        self.dz = min(max(self.dz + rate * dt, -g.force_diff_max_m), g.force_diff_max_m)
        if self.dz == 0.0 and self.leg_dz["left"] == 0.0 and self.leg_dz["right"] == 0.0:
            return
        pelvis = np.asarray(ref.pelvis_in_world, dtype=float)
        for leg, sign in (("left", 0.5), ("right", -0.5)):
            geo = self.geometry[leg]
            sole_in_pelvis = pelvis[:3, :3].T @ (plan_soles[leg] - pelvis[:3, 3])
            raise_m = sign * self.dz + self.leg_dz[leg]
            r = sole_in_pelvis + self.ankle_above_sole_m - geo.hip_in_pelvis_m + np.array([0.0, 0.0, raise_m])
            q[self.leg_index[leg]] = self.model.leg_angles_rad(r)

    def _swing_ik(self, leg, stance, ref, plan_soles, est, tilt, dt):
        """Joint angles putting the swing sole where the plan has it relative to the stance sole as
        it is (estimated): the planned displacement turned by the stance sole's rotation, so on a
        slope the foot lands on the plane of the stance foot, and parallel to it; in the estimated
        pelvis frame (small angles for the sole's orientation)."""
        stance_rot = est.sole_rot_in_world[stance] if self.gains.swing_on_stance_plane else np.eye(3)
        ground = _pitch_roll(stance_rot)
        sole = est.sole_pos_in_world_m[stance] + stance_rot @ (plan_soles[leg] - plan_soles[stance])
        if self.gains.swing_offset_return_s > 0:
            if not self.swinging[leg]:
                self.swing_offset[leg] = est.sole_pos_in_world_m[leg] - sole
            elif dt > 0 and not est.contact[leg]:
                self.swing_offset[leg] = self.swing_offset[leg] * math.exp(-dt / self.gains.swing_offset_return_s)
            sole = sole + self.swing_offset[leg]
            below = est.sole_pos_in_world_m[leg][2] - sole[2]
            if est.contact[leg] and below > 0:  # touched down early (higher ground): no deeper than it is
                self.swing_offset[leg][2] += below
                sole[2] += below
        ankle_in_world = sole + stance_rot @ self.ankle_above_sole_m
        geo = self.geometry[leg]
        r = est.pelvis_rot_in_world.T @ (ankle_in_world - est.pelvis_pos_in_world_m) - geo.hip_in_pelvis_m
        pelvis = np.asarray(ref.pelvis_in_world, dtype=float)
        r_plan = pelvis[:3, :3].T @ (plan_soles[leg] - pelvis[:3, 3]) + self.ankle_above_sole_m - geo.hip_in_pelvis_m
        self.landing_height_m[leg] = float(r[2] - r_plan[2])
        q_leg = np.array(self.model.leg_angles_rad(r))
        q_leg[3] += ground[0] - tilt[0]  # ankle pitch, ankle roll: the sole parallel to the stance sole
        q_leg[4] += ground[1] - tilt[1]
        return q_leg

    def step(self, time_ns: int, ref, plan_soles: dict, est: Estimate) -> Correction:
        """Correct the plan's tick `ref` (q, qd, phase, com, zmp; an archie_interfaces
        DecodedReference) with the estimate of the same tick. plan_soles: leg -> the plan's sole
        origin in world at this tick."""
        g = self.gains
        dt = 0.0 if self.prev_ns is None else (time_ns - self.prev_ns) * 1e-9
        self.prev_ns = time_ns
        p_d, dcm_ref, err = self._dcm(dt, np.asarray(ref.com, dtype=float), np.asarray(ref.zmp, dtype=float), est)
        q = np.array(ref.q, dtype=float)
        qd = np.array(ref.qd, dtype=float)
        swing = SWING_OF.get(ref.phase) if g.swing_tracking else None
        for leg in LEGS:
            plan_swing = leg == SWING_OF.get(ref.phase)
            self.touched_down[leg] = (not plan_swing) and (self.touched_down[leg] or bool(est.contact[leg]))
        for leg in LEGS:
            if leg == swing:
                self.leg_dz[leg] = 0.0
            elif g.landing_offset_return_s > 0 and self.swinging[leg]:  # landing: the leg starts where the foot is
                self.leg_dz[leg] = min(max(self.landing_height_m[leg], -g.force_diff_max_m), g.force_diff_max_m)
            elif g.landing_offset_return_s > 0 and dt > 0:
                self.leg_dz[leg] *= math.exp(-dt / g.landing_offset_return_s)
        self._force_difference(dt, ref, plan_soles, p_d, est, q)
        p_d = self._foot_damping(dt, p_d, est, q, qd)
        R = est.pelvis_rot_in_world
        tilt = _pitch_roll(R)
        tilt_rate = est.pelvis_ang_vel_in_pelvis_rad_s[[1, 0]]
        if g.attitude_lowpass_s > 0 and dt > 0:
            self.tilt_lp = self.tilt_lp + min(dt / g.attitude_lowpass_s, 1.0) * (tilt - self.tilt_lp)
        else:
            self.tilt_lp = tilt
        hip = np.clip(g.attitude_gain * self.tilt_lp + g.attitude_rate_gain_s * tilt_rate,
                      -g.attitude_max_offset_rad, g.attitude_max_offset_rad)
        for leg in LEGS:
            idx = self.leg_index[leg]
            if leg == swing:
                target = self._swing_ik(leg, "left" if leg == "right" else "right", ref, plan_soles, est, tilt, dt)
            else:
                target = q[idx].copy()
                ip, ir = self.hip_index[leg]
                target[list(idx).index(ip)] += hip[0]
                target[list(idx).index(ir)] += hip[1]
            if (leg == swing) != self.swinging[leg] and self.prev_q is not None:  # a change of law: blend
                self.blend[leg] = self.prev_q[idx] - target
                self.swinging[leg] = leg == swing
            elif dt > 0:
                self.blend[leg] = self.blend[leg] * math.exp(-dt / g.blend_s)
            q[idx] = target + self.blend[leg]
        self.prev_q = q.copy()
        return Correction(q, qd, np.array([p_d[0], p_d[1], 0.0]), dcm_ref, err,
                          {leg: tuple(self.theta[leg]) for leg in LEGS}, tuple(hip),
                          self._support_phase(ref.phase, est), self._load_scale(dt, est))

    def _support_phase(self, plan_phase: str, est: Estimate) -> str:
        """Equation 8: the feedforward's support phase from the sensed contacts."""
        if not self.gains.sensed_support_phase:
            return plan_phase
        # a foot the plan has on the ground counts once it touched down since its swing (a landed foot
        # that bounces off for some ticks keeps its share); a swing foot counts while it is loaded
        left, right = (bool(est.contact[leg]) or self.touched_down[leg] for leg in LEGS)
        if left and right:
            return "double_support"
        return "left_stance" if left else "right_stance" if right else plan_phase

    def _load_scale(self, dt: float, est: Estimate) -> float:
        """Equation 9: the low-passed ratio of the sensed load to the model's weight above the sensors."""
        tau = self.gains.load_scale_filter_s
        if tau > 0 and dt > 0 and (est.contact["left"] or est.contact["right"]):
            seen = sum(max(est.normal_force_n[leg], 0.0) for leg in LEGS) / self.sensed_weight_n
            seen = min(max(seen, LOAD_SCALE_BOUNDS[0]), LOAD_SCALE_BOUNDS[1])
            self.load_scale += min(dt / tau, 1.0) * (seen - self.load_scale)
        return self.load_scale
