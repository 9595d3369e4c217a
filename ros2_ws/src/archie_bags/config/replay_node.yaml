# Generated from the node's parameter spec by scripts/generate_node_configs.py: do not edit.
replay_node:
  ros__parameters:
    # bag directory to replay (mcap or sqlite3)
    bag_path: ''
    # playback speed factor [in (0, 1000]]
    rate: 1.0
    # skip this many seconds of the bag's start [>= 0]
    start_offset_s: 0.0
    # topics to replay; [''] or empty = every topic of the bag
    topics: ['']
    # start again at the end
    loop: false
    # 'receive': recorded (receive) times, like ros2 bag play; 'header': header stamps (tick times) for stamped messages, to re-run nodes against a lockstep recording [one of receive, header]
    timing: receive
    # publish /clock from the playback (bag) time
    publish_clock: true
    # /clock publication rate while playing (Hz) [in [1, 10000]]
    clock_rate_hz: 200.0
    # wall seconds to wait before playing (discovery) [in [0, 60]]
    start_delay_s: 0.5
    # before playing, wait until every replayed topic has this many subscribers [in [0, 100]]
    wait_for_subscribers: 0
    # longest wait for subscribers (s) [in [0, 3600]]
    wait_timeout_s: 10.0
    # end the node when the bag is played (without loop)
    exit_when_done: true
