# gait_node defaults (ROS params-file). Ranges and reasons: docs/gait.md.
gait_node:
  ros__parameters:
    control_rate_hz: 200.0       # tick k stamped k/control_rate_hz
    autostart: true              # else wait for /gait/start (std_srvs/Trigger)
    lookahead_ticks: 0           # publish ahead of the clock (1 for a lockstep simulator)
    start_subscribers: 0         # sim time: first reference waits for this many matched subscribers per topic (1 = a recorder)
    step_lengths_m: [0.30, 0.30] # paper: first foot lands 30 cm ahead, second 60 cm
    n_steps: 0                   # > 0: n_steps steps of step_length_m instead of the list
    step_length_m: 0.30
    first_swing_leg: right
    single_support_s: 0.8
    double_support_s: 0.3
    swing_height_m: 0.04
    zmp_heel_to_toe_m: 0.06
    walking_com_drop_m: 0.04
    crouch_s: 1.0
    initial_stand_s: 2.8         # >= preview_s + crouch_s
    final_stand_s: 2.5           # > crouch_s
    preview_s: 1.6               # Kajita 2003
    preview_qe: 1.0              # Kajita 2003
    preview_r: 1.0e-6            # Kajita 2003
    max_reach_ratio: 0.99
