# Push-recovery map of the paper's walk, stabilized controller: 0.1 s pushes on the pelvis in four directions at three
# moments, the largest survived impulse found by bisection (docs/img/push_recovery_map.png).
# Run: archie_sweep ros2_ws/src/archie_sweep/config/push_map.yaml --out sweeps/push_map
name: push_map
backend: inprocess
base: {steps: 2, controller: stabilized}
grid:
  push_direction_deg: [0, 90, 180, 270]
  push_time_s: [2.0, 3.0, 4.0]
bisect:
  axis: push_impulse_ns
  lo: 0.0
  hi: 3.0
  iterations: 5
