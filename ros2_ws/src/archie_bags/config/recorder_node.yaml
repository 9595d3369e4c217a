recorder_node:
  ros__parameters:
    topics:
      - /gait/joint_trajectory
      - /gait/joint_reference
      - /gait/support_phase
      - /gait/pelvis_reference
      - /gait/zmp_reference
      - /gait/com_reference
      - /gait/walk_state
      - /archie/joint_command
      - /dynamics/left_foot_wrench
      - /dynamics/right_foot_wrench
      - /dynamics/zmp
      - /dynamics/admissibility
      - /clock
      - /joint_states
      - /sim/left_foot_wrench
      - /sim/right_foot_wrench
      - /sim/left_ankle_wrench
      - /sim/right_ankle_wrench
      - /sim/zmp
      - /sim/pelvis_odometry
      - /sim/status
      - /robot_description
    output_dir: ""
    storage: mcap
    drain_timeout_s: 2.0
    use_sim_time: true
