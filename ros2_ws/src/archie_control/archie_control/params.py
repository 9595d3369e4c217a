"""The balance controller's parameters (ROS-free spec): the torque node declares them in mode
stabilized; docs/control.md explains each gain."""
from __future__ import annotations

from dataclasses import fields
from typing import Any, Mapping

from archie_interfaces.parameters import Param
from archie_interfaces.parameters import validate as validate_spec

from .estimator import EstimatorConfig
from .stabilizer import StabilizerGains

_G, _E = StabilizerGains(), EstimatorConfig()

SPEC = (
    Param("dcm_k_per_s", _G.dcm_k_per_s, "DCM feedback: the DCM error decays as exp(-k t); desired ZMP = planned ZMP "
                                         "+ (1 + k/omega0) * DCM error (1/s)", bounds=(0.0, 100.0)),
    Param("dcm_integral_per_s", _G.dcm_integral_per_s, "DCM feedback: integral gain on the DCM error (1/s)",
          bounds=(0.0, 100.0)),
    Param("zmp_margin_m", _G.zmp_margin_m, "the desired ZMP is kept this far inside the contact soles (m)",
          bounds=(0.0, 0.05)),
    Param("ankle_damping_nms_per_rad", _G.ankle_damping_nms_per_rad, "foot damping D: ankle offset rate = (sensed - "
          "desired ground moment) / D (N m s/rad)", bounds=(1e-3, 1e3), exclusive=(True, False)),
    Param("ankle_return_s", _G.ankle_return_s, "foot damping: the ankle offset of a foot in the air returns to the "
                                               "plan with this time constant (s)", bounds=(1e-3, 1e3)),
    Param("ankle_return_stance_s", _G.ankle_return_stance_s, "foot damping: ... while the foot is on the ground "
          "(long: a foot lying flat on a slope stays so) (s)", bounds=(1e-3, 1e3)),
    Param("ankle_max_offset_rad", _G.ankle_max_offset_rad, "bound of the foot damping's ankle offsets (rad)",
          bounds=(0.0, 0.5)),
    Param("attitude_gain", _G.attitude_gain, "pelvis attitude: hip offset per radian of sensed pelvis tilt (rad/rad)",
          bounds=(0.0, 5.0)),
    Param("attitude_rate_gain_s", _G.attitude_rate_gain_s, "pelvis attitude: hip offset per rad/s of sensed tilt "
                                                           "rate (s)", bounds=(0.0, 1.0)),
    Param("attitude_lowpass_s", _G.attitude_lowpass_s, "pelvis attitude: the sensed tilt the hip offsets answer "
          "is low-passed with this time constant (s; a slow lean is corrected, a fast oscillation not fed back); "
          "0 = as sensed", bounds=(0.0, 10.0)),
    Param("attitude_max_offset_rad", _G.attitude_max_offset_rad, "bound of the attitude's hip offsets (rad)",
          bounds=(0.0, 0.5)),
    Param("force_diff_gain_m_per_ns", _G.force_diff_gain_m_per_ns, "foot force difference control: leg length "
          "rate per newton of the difference of the feet's normal forces from the desired one (m/(N s)); 0 = off",
          bounds=(0.0, 0.1)),
    Param("force_diff_return_s", _G.force_diff_return_s, "foot force difference control: the legs return to the "
          "plan's lengths with this time constant (s)", bounds=(1e-3, 1e3)),
    Param("force_diff_share_from_cop", _G.force_diff_share_from_cop, "foot force difference control: the desired "
          "split of the load from the feet's desired centres of pressure of the ZMP distribution (a desired ZMP in "
          "one sole puts all the load on it); false: from the desired ZMP's place between the sole origins"),
    Param("force_diff_max_m", _G.force_diff_max_m, "bound of the leg length difference (m)", bounds=(0.0, 0.1)),
    Param("ground_search_m_s", _G.ground_search_m_s, "ground search: in double support a foot still unloaded is "
          "lowered at this speed (m/s; the leg length difference of the force difference control); 0 = off",
          bounds=(0.0, 1.0)),
    Param("swing_offset_return_s", _G.swing_offset_return_s, "swing tracking: the swing sole starts from where it "
          "lifted off (uneven ground); that offset from the plan decays with this time constant (s); 0 = off",
          bounds=(0.0, 10.0)),
    Param("landing_offset_return_s", _G.landing_offset_return_s, "a leg that lands keeps the height the swing "
          "gave its foot relative to the plan (slopes, steps: no push into the ground at the change of law); that "
          "offset decays with this time constant (s); 0 = off", bounds=(0.0, 100.0)),
    Param("swing_on_stance_plane", _G.swing_on_stance_plane, "swing tracking: the planned displacement from the "
          "stance sole is turned by the stance sole's tilt and the swing sole kept parallel to it (the foot lands on "
          "the plane of a slope); false: level, at the planned height relative to the stance sole"),
    Param("swing_tracking", _G.swing_tracking, "the swing foot follows the plan relative to the stance sole as it is "
                                               "(estimated), in the estimated pelvis frame; false: the plan's joints"),
    Param("blend_s", _G.blend_s, "a leg changing between swing tracking and support fades in with this time "
                                 "constant (s)", bounds=(1e-3, 1.0)),
    Param("attitude_filter_s", _E.attitude_filter_s, "pelvis attitude: the gyro-integrated attitude follows the "
          "IMU's orientation with this time constant (complementary filter; s); 0 = the IMU's orientation as is",
          bounds=(0.0, 10.0)),
    Param("com_offset_filter_s", _G.com_offset_filter_s, "CoM offset estimation: the offset of the measured ZMP "
          "from the model's (pendulum) ZMP is tracked with this time constant and added to the CoM (s); 0 = off",
          bounds=(0.0, 100.0)),
    Param("com_offset_max_m", _G.com_offset_max_m, "bound of the estimated CoM offset (m)", bounds=(0.0, 0.2)),
    Param("sensed_support_phase", _G.sensed_support_phase, "the Newton-Euler feedforward is computed for the "
          "support phase of the sensed contacts (both feet loaded: double support, one: its single support, none: "
          "the plan's); false: the plan's phase"),
    Param("load_scale_filter_s", _G.load_scale_filter_s, "load scale: the feedforward torques are multiplied by "
          "the ratio of the sensed load to the model's weight above the F/T sensors, low-passed with this time "
          "constant (s; bounded 0.5..1.5; the robot's masses off by one factor); 0 = off", bounds=(0.0, 100.0)),
    Param("contact_on_n", _E.contact_on_n, "a foot is in contact once its sensed normal force exceeds this (N)",
          bounds=(0.0, 1e3)),
    Param("contact_off_n", _E.contact_off_n, "... and until it drops below this (N), < contact_on_n",
          bounds=(0.0, 1e3)),
)


def gains_from(values: Mapping[str, Any]) -> tuple[StabilizerGains, EstimatorConfig]:
    """Validated (gains, estimator config) from parameter values (missing: defaults); ValueError
    names the parameter."""
    names = {p.name for p in SPEC}
    v = validate_spec(SPEC, {k: val for k, val in values.items() if k in names})
    if not v["contact_off_n"] < v["contact_on_n"]:
        raise ValueError(f"parameter contact_off_n={v['contact_off_n']}: must be below contact_on_n={v['contact_on_n']}")
    return (StabilizerGains(**{f.name: v[f.name] for f in fields(StabilizerGains)}),
            EstimatorConfig(**{f.name: v[f.name] for f in fields(EstimatorConfig)}))
