# sim_node defaults (docs/sim.md). Units in the names: nm_per_rad = N m/rad, nms_per_rad = N m s/rad.
sim_node:
  ros__parameters:
    # physics step rate (Hz); an integer multiple of control_rate_hz
    physics_rate_hz: 1000.0
    # control tick rate (Hz): /clock, measurements, one command per tick
    control_rate_hz: 200.0
    # servo stiffness of the hip_roll joints (N m/rad)
    kp_hip_roll_nm_per_rad: 300.0
    # servo stiffness of the hip_pitch joints (N m/rad)
    kp_hip_pitch_nm_per_rad: 300.0
    # servo stiffness of the knee joints (N m/rad)
    kp_knee_nm_per_rad: 300.0
    # servo stiffness of the ankle_pitch joints (N m/rad)
    kp_ankle_pitch_nm_per_rad: 200.0
    # servo stiffness of the ankle_roll joints (N m/rad)
    kp_ankle_roll_nm_per_rad: 200.0
    # servo damping of the hip_roll joints (N m s/rad)
    kd_hip_roll_nms_per_rad: 2.0
    # servo damping of the hip_pitch joints (N m s/rad)
    kd_hip_pitch_nms_per_rad: 2.0
    # servo damping of the knee joints (N m s/rad)
    kd_knee_nms_per_rad: 2.0
    # servo damping of the ankle_pitch joints (N m s/rad)
    kd_ankle_pitch_nms_per_rad: 0.5
    # servo damping of the ankle_roll joints (N m s/rad)
    kd_ankle_roll_nms_per_rad: 0.5
    # servo torque limit as a multiple of the model's effort limit
    effort_limit_scale: 1.0
    # Coulomb friction coefficient foot-ground
    lateral_friction: 1.0
    # open the pybullet GUI (default headless)
    gui: false
    # fall if the pelvis origin is below this height (m)
    fall_min_pelvis_height_m: 0.35
    # fall if the pelvis z axis tilts more than this from vertical (rad)
    fall_max_tilt_rad: 0.6
    # below this normal force a CoP/ZMP is undefined (NaN) (N)
    min_normal_force_n: 1.0
    # pybullet constraint solver iterations per step
    solver_iterations: 50
    # lockstep (advance a tick when its command arrived) or realtime (wall-clock paced)
    time_mode: lockstep
    # end the run after this much sim time (s); 0 = run until SIGINT
    duration_s: 0.0
    # lockstep: fail the run (exit 4) after waiting this long (wall s) for a command
    lockstep_timeout_s: 30.0
    # lockstep: re-publish /clock this often (wall s) while waiting
    clock_republish_period_s: 0.5
    # publish /sim/status every this much sim time (s)
    status_period_s: 1.0
    # wait up to this long (wall s) for start_clock_subscribers matched /clock subscribers (and, in lockstep, a matched command publisher) before tick 0
    start_wait_s: 10.0
    # matched /clock subscriptions to wait for before tick 0 (the walk: 5, every node's; a reader not yet matched would miss tick 0)
    start_clock_subscribers: 1
    # matched /sim/status subscriptions to wait for before tick 0 (the walk: 2, the recorder and the live monitor)
    start_status_subscribers: 0
    # then wait this long (wall s) more for the other subscribers' discovery
    start_grace_s: 0.5
    # before tick 0 also wait until every measurement topic has this many matched subscribers (1 = a recorder)
    start_subscribers: 0
    # realtime: at most this many overdue ticks run back to back
    realtime_max_catchup_ticks: 10
