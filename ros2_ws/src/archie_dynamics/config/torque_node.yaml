# Generated from the node's parameter spec by scripts/generate_node_configs.py: do not edit.
torque_node:
  ros__parameters:
    # Coulomb friction coefficient mu of the sole-ground contact; admissibility requires |f_t| <= mu f_n on every loaded foot [in (0, 10]]
    friction_coefficient: 0.6
    # sole rooting the DH chain in double support (results do not depend on it beyond rounding) [one of left, right]
    double_support_root: left
    # references (distinct stamps) kept while waiting for their missing parts; the oldest is dropped with a warning beyond it [in [1, 1000]]
    buffer_size: 20
