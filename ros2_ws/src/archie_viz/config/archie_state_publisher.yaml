# Generated from the node's parameter spec by scripts/generate_node_configs.py: do not edit.
archie_state_publisher:
  ros__parameters:
    # publish /tf at most this often (sim time, Hz); 0 = every /joint_states message (the control rate) [in [0, 10000]]
    publish_rate_hz: 0.0
    # robot parameter file (default: the packaged archie.yaml)
    params_file: ''
