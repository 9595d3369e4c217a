replay_node:
  ros__parameters:
    bag_path: ""
    rate: 1.0
    start_offset_s: 0.0
    topics: [""]
    loop: false
    timing: receive
    publish_clock: true
    clock_rate_hz: 200.0
    start_delay_s: 0.5
    wait_for_subscribers: 0
    wait_timeout_s: 10.0
    exit_when_done: true
