# Generated from the node's parameter spec by scripts/generate_node_configs.py: do not edit.
torque_node:
  ros__parameters:
    # feedforward: the plan's joint reference and its Newton-Euler torques, sent ahead of the tick (the paper's open loop); stabilized: the command of tick k waits for the measurements of tick k and the balance controller corrects it [one of feedforward, stabilized]
    mode: feedforward
    # Coulomb friction coefficient mu of the sole-ground contact; admissibility requires |f_t| <= mu f_n on every loaded foot [in (0, 10]]
    friction_coefficient: 0.6
    # sole rooting the DH chain in double support (results do not depend on it beyond rounding) [one of left, right]
    double_support_root: left
    # references (distinct stamps) kept while waiting for their missing parts; the oldest is dropped with a warning beyond it [in [1, 1000]]
    buffer_size: 20
    # a reference position outside the model's joint limits widened by this much is dropped (rad) [in [0, 1]]
    joint_position_margin_rad: 0.1
    # a reference acceleration beyond this is dropped (rad/s^2; the model gives none); velocities are bounded by the model's velocity limit [in [1, 1e+06]]
    max_joint_acceleration_rad_s2: 2000.0
    # a reference stamped further than this from the node's clock is dropped (s; 0 = no check; checked under use_sim_time only, from the first clock message on) [in [0, 1e+06]]
    max_stamp_offset_s: 1.0
    # DCM feedback: the DCM error decays as exp(-k t); desired ZMP = planned ZMP + (1 + k/omega0) * DCM error (1/s) [in [0, 100]]
    dcm_k_per_s: 3.0
    # DCM feedback: integral gain on the DCM error (1/s) [in [0, 100]]
    dcm_integral_per_s: 0.0
    # the desired ZMP is kept this far inside the contact soles (m) [in [0, 0.05]]
    zmp_margin_m: 0.01
    # foot damping D: ankle offset rate = (sensed - desired ground moment) / D (N m s/rad) [in (0.001, 1000]]
    ankle_damping_nms_per_rad: 4.0
    # foot damping: the ankle offset of a foot in the air returns to the plan with this time constant (s) [in [0.001, 1000]]
    ankle_return_s: 0.5
    # foot damping: ... while the foot is on the ground (long: a foot lying flat on a slope stays so) (s) [in [0.001, 1000]]
    ankle_return_stance_s: 5.0
    # bound of the foot damping's ankle offsets (rad) [in [0, 0.5]]
    ankle_max_offset_rad: 0.15
    # pelvis attitude: hip offset per radian of sensed pelvis tilt (rad/rad) [in [0, 5]]
    attitude_gain: 1.0
    # pelvis attitude: hip offset per rad/s of sensed tilt rate (s) [in [0, 1]]
    attitude_rate_gain_s: 0.0
    # pelvis attitude: the sensed tilt the hip offsets answer is low-passed with this time constant (s; a slow lean is corrected, a fast oscillation not fed back); 0 = as sensed [in [0, 10]]
    attitude_lowpass_s: 0.3
    # bound of the attitude's hip offsets (rad) [in [0, 0.5]]
    attitude_max_offset_rad: 0.2
    # foot force difference control: leg length rate per newton of the difference of the feet's normal forces from the desired one (m/(N s)); 0 = off [in [0, 0.1]]
    force_diff_gain_m_per_ns: 0.0015
    # foot force difference control: the legs return to the plan's lengths with this time constant (s) [in [0.001, 1000]]
    force_diff_return_s: 1.0
    # foot force difference control: the desired split of the load from the feet's desired centres of pressure of the ZMP distribution (a desired ZMP in one sole puts all the load on it); false: from the desired ZMP's place between the sole origins
    force_diff_share_from_cop: true
    # bound of the leg length difference (m) [in [0, 0.1]]
    force_diff_max_m: 0.05
    # ground search: in double support a foot still unloaded is lowered at this speed (m/s; the leg length difference of the force difference control); 0 = off [in [0, 1]]
    ground_search_m_s: 0.1
    # swing tracking: the swing sole starts from where it lifted off (uneven ground); that offset from the plan decays with this time constant (s); 0 = off [in [0, 10]]
    swing_offset_return_s: 0.1
    # a leg that lands keeps the height the swing gave its foot relative to the plan (slopes, steps: no push into the ground at the change of law); that offset decays with this time constant (s); 0 = off [in [0, 100]]
    landing_offset_return_s: 1.0
    # swing tracking: the planned displacement from the stance sole is turned by the stance sole's tilt and the swing sole kept parallel to it (the foot lands on the plane of a slope); false: level, at the planned height relative to the stance sole
    swing_on_stance_plane: true
    # the swing foot follows the plan relative to the stance sole as it is (estimated), in the estimated pelvis frame; false: the plan's joints
    swing_tracking: true
    # a leg changing between swing tracking and support fades in with this time constant (s) [in [0.001, 1]]
    blend_s: 0.05
    # pelvis attitude: the gyro-integrated attitude follows the IMU's orientation with this time constant (complementary filter; s); 0 = the IMU's orientation as is [in [0, 10]]
    attitude_filter_s: 0.2
    # CoM offset estimation: the offset of the measured ZMP from the model's (pendulum) ZMP is tracked with this time constant and added to the CoM (s); 0 = off [in [0, 100]]
    com_offset_filter_s: 1.0
    # bound of the estimated CoM offset (m) [in [0, 0.2]]
    com_offset_max_m: 0.05
    # the Newton-Euler feedforward is computed for the support phase of the sensed contacts (both feet loaded: double support, one: its single support, none: the plan's); false: the plan's phase
    sensed_support_phase: true
    # load scale: the feedforward torques are multiplied by the ratio of the sensed load to the model's weight above the F/T sensors, low-passed with this time constant (s; bounded 0.5..1.5; the robot's masses off by one factor); 0 = off [in [0, 100]]
    load_scale_filter_s: 0.5
    # a foot is in contact once its sensed normal force exceeds this (N) [in [0, 1000]]
    contact_on_n: 8.0
    # ... and until it drops below this (N), < contact_on_n [in [0, 1000]]
    contact_off_n: 3.0
