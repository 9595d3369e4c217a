# Defaults of archie_dynamics torque_node (descriptions: archie_dynamics/params.py, docs/dynamics.md).
torque_node:
  ros__parameters:
    friction_coefficient: 0.6
    distribution_method: zmp_ratio
    double_support_root: left
    buffer_size: 20
