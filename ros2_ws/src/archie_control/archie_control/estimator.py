"""State estimation of Archie from its own sensors (ROS-free): joint encoders, the IMU and the
ankle force/torque sensors. Never the simulator's ground truth.

Per tick, with omega the pelvis angular velocity (the gyro) and R the pelvis attitude: the IMU's
orientation (composed with its mount) fused with the gyro by a complementary filter (Mahony et
al. 2008, the passive filter on SO(3)): R <- R exp(omega dt) exp(dt/tau log((R exp(omega dt))^T
R_imu)), so the gyro carries fast motion and the IMU's orientation, noisy per sample but
drift-free, corrects with time constant tau = attitude_filter_s (0: the IMU's orientation as is):
- contacts: a foot is in contact once its sensed normal force exceeds `contact_on_n` and until it
  drops below `contact_off_n` (hysteresis, so a foot touching down does not chatter);
- leg odometry: a contact sole is anchored in world where it touched down (the first anchors: the
  planned soles at tick 0); the pelvis is at anchor - R s(q) (s: sole origin in the pelvis frame,
  forward kinematics), averaged over the contact soles weighted by their normal force;
- CoM: c = p + R g(q) (g: whole-body CoM in the pelvis frame); its velocity from the kinematics
  with each contact sole at rest: c' = omega x (c - s_w) + R (g'(q, qd) - s'(q, qd)) (weighted as
  above), so no finite difference and no lag;
- measured ZMP: each loaded foot's centre of pressure from its wrench at the sole origin
  (x = -M_y / F_z, y = M_x / F_z, sole frame) placed in world by the estimated sole pose, averaged
  weighted by F_z (the ZMP on flat ground of the two feet);
- DCM (capture point): xi = c + c' / omega_0, omega_0 = sqrt(g / z) (Englsberger et al. 2015,
  eq. 3; z: the CoM height above the contact soles).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from archie_description.model import LEGS, ArchieModel
from archie_description.pinocchio_model import build_pinocchio_model


@dataclass(frozen=True)
class Estimate:
    """The estimated state at one tick (world frame, SI). Per-leg dicts keyed 'left'/'right'."""

    time_ns: int
    pelvis_pos_in_world_m: np.ndarray
    pelvis_rot_in_world: np.ndarray
    pelvis_ang_vel_in_pelvis_rad_s: np.ndarray
    pelvis_vel_in_world_m_s: np.ndarray
    com_in_world_m: np.ndarray
    com_vel_in_world_m_s: np.ndarray
    dcm_in_world_m: np.ndarray       # (3,) z = the CoM's
    omega0_rad_s: float
    contact: dict                    # leg -> bool
    normal_force_n: dict             # leg -> sensed F_z (N)
    ankle_wrench: dict               # leg -> (6,) the sensed wrench at the sole origin, sole frame
    sole_pos_in_world_m: dict
    sole_rot_in_world: dict
    zmp_in_world_m: np.ndarray       # (3,), NaN when no foot is loaded


@dataclass(frozen=True)
class EstimatorConfig:
    contact_on_n: float = 8.0
    contact_off_n: float = 3.0
    attitude_filter_s: float = 0.2


class StateEstimator:
    """Leg odometry + IMU attitude + F/T contacts; one instance per run (it keeps anchors)."""

    def __init__(self, model: ArchieModel, config: EstimatorConfig | None = None):
        self.model = model
        self.config = config or EstimatorConfig()
        if not 0 <= self.config.contact_off_n < self.config.contact_on_n:
            raise ValueError(f"contact thresholds: need 0 <= contact_off_n ({self.config.contact_off_n}) "
                             f"< contact_on_n ({self.config.contact_on_n})")
        self.pm = build_pinocchio_model(model)
        self.data = self.pm.createData()
        self.data_plan = self.pm.createData()  # the plan's soles (controller.plan_soles)
        self.sole_frame = {leg: self.pm.getFrameId(f"{leg}_sole") for leg in LEGS}
        # the IMU's mount: imu_link's rotation in the pelvis frame (identity if the model has no imu_link)
        self.imu_rot_in_pelvis = (self.pm.frames[self.pm.getFrameId("imu_link")].placement.rotation.copy()
                                  if self.pm.existFrame("imu_link") else np.eye(3))
        self.gravity = float(model.gravity_m_s2)
        self._conf = np.zeros(self.pm.nq)
        self._conf[6] = 1.0
        self._vel = np.zeros(self.pm.nv)
        self.reset()

    def reset(self, sole_pos_in_world_m: dict | None = None, pelvis_pos_in_world_m=None) -> None:
        """Anchors for the first tick: both soles where given (the plan's soles at tick 0)."""
        self.anchor = {} if sole_pos_in_world_m is None else {
            leg: np.asarray(p, dtype=float).copy() for leg, p in sole_pos_in_world_m.items()}
        self.contact = {leg: leg in self.anchor for leg in LEGS}
        self.pelvis_pos = None if pelvis_pos_in_world_m is None else np.asarray(pelvis_pos_in_world_m, float).copy()
        self.pelvis_vel = np.zeros(3)
        self.last_ns = None
        self.attitude = None

    def _fuse_attitude(self, rot_imu: np.ndarray, gyro_in_pelvis: np.ndarray, dt: float) -> np.ndarray:
        """The complementary filter of the module docstring; the first tick takes the IMU's."""
        tau = self.config.attitude_filter_s
        if self.attitude is None or tau <= 0 or dt <= 0:
            self.attitude = rot_imu.copy()
            return self.attitude
        pred = self.attitude @ pin.exp3(gyro_in_pelvis * dt)
        self.attitude = pred @ pin.exp3(min(dt / tau, 1.0) * pin.log3(pred.T @ rot_imu))
        return self.attitude

    def kinematics(self, q_rad, qd_rad_s):
        """Pelvis-frame CoM, CoM velocity, sole poses and sole velocities of joint state (q, qd):
        one first-order forward kinematics with the CoM (pin.centerOfMass, no subtree CoMs) and the
        placements of the two sole frames only."""
        self._conf[7:] = q_rad
        self._vel[6:] = qd_rad_s
        pm, data = self.pm, self.data
        pin.centerOfMass(pm, data, self._conf, self._vel, False)
        com, vcom = data.com[0].copy(), data.vcom[0].copy()
        soles = {}
        for leg, fid in self.sole_frame.items():
            oMf = pin.updateFramePlacement(pm, data, fid)
            v = pin.getFrameVelocity(pm, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
            soles[leg] = (oMf.translation.copy(), oMf.rotation.copy(), np.array(v))
        return com, vcom, soles

    def sole_positions(self, q_rad) -> dict:
        """leg -> sole origin in the pelvis frame at joint positions q (zero-order forward
        kinematics, the two sole frames only; the same floats as `kinematics`)."""
        self._conf[7:] = q_rad
        pm, data = self.pm, self.data_plan
        pin.forwardKinematics(pm, data, self._conf)
        return {leg: pin.updateFramePlacement(pm, data, fid).translation.copy() for leg, fid in self.sole_frame.items()}

    def _contacts(self, fz: dict) -> None:
        c = self.config
        for leg in LEGS:
            if self.contact[leg]:
                self.contact[leg] = fz[leg] >= c.contact_off_n
            else:
                self.contact[leg] = fz[leg] > c.contact_on_n

    def update(self, time_ns: int, q_rad, qd_rad_s, pelvis_rot_in_world, gyro_in_pelvis_rad_s,
               ankle_wrench: dict) -> Estimate:
        """One tick. ankle_wrench: leg -> (Fx, Fy, Fz, Mx, My, Mz) of the ground on the foot at the
        sole origin, sole frame (the F/T sensor's reading moved there). The 3-vector arithmetic is in
        plain floats (numpy's per-call cost is most of it for 3 elements), each rotation product a
        numpy matmul as the formulas of the module docstring write it."""
        gyro = np.asarray(gyro_in_pelvis_rad_s, dtype=float)
        dt = 0.0 if self.last_ns is None else (time_ns - self.last_ns) * 1e-9
        self.last_ns = time_ns
        R = self._fuse_attitude(np.asarray(pelvis_rot_in_world, dtype=float), gyro, dt)
        omega = (R @ gyro).tolist()
        com_p, vcom_p, soles = self.kinematics(q_rad, qd_rad_s)
        fz = {leg: float(ankle_wrench[leg][2]) for leg in LEGS}
        self._contacts(fz)
        contacts = [leg for leg in LEGS if self.contact[leg]]
        rs = {leg: R @ soles[leg][0] for leg in LEGS}  # sole origin - pelvis, world axes
        if self.pelvis_pos is None:  # first tick: from the given anchors
            known = [leg for leg in LEGS if leg in self.anchor]
            if not known:
                raise ValueError("state estimator: no sole anchor at the first tick (call reset with the soles)")
            self.pelvis_pos = np.mean([self.anchor[leg] - rs[leg] for leg in known], axis=0)
        pelvis = self.pelvis_pos.tolist()
        for leg in LEGS:
            if self.contact[leg] and leg not in self.anchor:  # touchdown: anchor where the foot is now
                self.anchor[leg] = self.pelvis_pos + rs[leg]
            elif not self.contact[leg]:
                self.anchor.pop(leg, None)
        cw = (R @ com_p).tolist()          # CoM - pelvis, world axes
        rv = (R @ vcom_p).tolist()
        wx = _cross(omega, cw)
        if contacts:
            fw = [max(fz[leg], 1e-3) for leg in contacts]
            total = sum(fw)
            pos, vcom = [0, 0, 0], [0, 0, 0]
            for f, leg in zip(fw, contacts):
                w = f / total
                a, r = self.anchor[leg].tolist(), rs[leg].tolist()
                rel = _cross(omega, [cw[i] - r[i] for i in range(3)])
                dv = (R @ (vcom_p - soles[leg][2])).tolist()
                pos = [pos[i] + w * (a[i] - r[i]) for i in range(3)]
                vcom = [vcom[i] + w * (rel[i] + dv[i]) for i in range(3)]
            pvel = [vcom[i] - wx[i] - rv[i] for i in range(3)]
            pelvis = pos
        else:  # flight (or a fall): ballistic pelvis, no odometry
            pvel = self.pelvis_vel.tolist()
            pelvis = [pelvis[i] + pvel[i] * dt for i in range(3)]
            vcom = [pvel[i] + wx[i] + rv[i] for i in range(3)]
        self.pelvis_pos, self.pelvis_vel = np.array(pelvis), np.array(pvel)
        sole_pos = {leg: self.pelvis_pos + rs[leg] for leg in LEGS}
        sole_rot = {leg: R @ soles[leg][1] for leg in LEGS}
        zmp = measured_zmp_in_world_m(ankle_wrench, sole_pos, sole_rot, self.config.contact_off_n)
        com = [pelvis[i] + cw[i] for i in range(3)]
        ground_z = (sum(float(sole_pos[leg][2]) for leg in contacts) / len(contacts) if contacts
                    else min(float(sole_pos[leg][2]) for leg in LEGS))
        height = max(com[2] - ground_z, 1e-3)
        omega0 = math.sqrt(self.gravity / height)
        dcm = [com[i] + vcom[i] / omega0 for i in range(3)]
        wrenches = {leg: np.asarray(ankle_wrench[leg], dtype=float) for leg in LEGS}
        return Estimate(time_ns, self.pelvis_pos.copy(), R.copy(), gyro.copy(), self.pelvis_vel.copy(), np.array(com),
                        np.array(vcom), np.array(dcm), omega0, dict(self.contact), fz, wrenches, sole_pos, sole_rot, zmp)


def _cross(a, b) -> list:
    """a x b of two float 3-sequences (the products and differences of np.cross)."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def measured_zmp_in_world_m(ankle_wrench: dict, sole_pos: dict, sole_rot: dict, min_normal_force_n: float) -> np.ndarray:
    """ZMP (world) of the feet's sensed wrenches at their sole origins (sole frames): the F_z-weighted
    mean of each loaded foot's centre of pressure; NaN when no foot carries min_normal_force_n."""
    total, acc = 0.0, np.zeros(3)
    for leg in LEGS:
        w = ankle_wrench[leg]
        fz = float(w[2])
        if fz > min_normal_force_n:
            cop = np.array([-float(w[4]) / fz, float(w[3]) / fz, 0.0])
            acc += fz * (sole_pos[leg] + sole_rot[leg] @ cop)
            total += fz
    return acc / total if total > 0 else np.full(3, np.nan)
