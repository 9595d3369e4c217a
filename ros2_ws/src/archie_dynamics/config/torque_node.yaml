# Generated from the node's parameter spec by scripts/generate_node_configs.py: do not edit.
torque_node:
  ros__parameters:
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
