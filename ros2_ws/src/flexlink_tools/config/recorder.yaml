/**:
  ros__parameters:
    # Topics to record, separated by spaces or commas; relative names resolve in the node namespace.
    topics: 'cmd_accel_raw cmd_accel link_state shaper_status'
    # Bag folder to create (rosbag2 layout, MCAP storage); must not exist.
    output_dir: ''
    # Longest time between flushes to disk: what a SIGKILL can lose. [s]
    flush_period_s: 0.5
    # Warn about topics without publishers after this long (they are still subscribed when they appear). [s]
    discovery_timeout_s: 10.0
    # Subscription queue depth per topic. [messages]
    queue_depth: 1000
    # rclpy executor (scripts/flexlink bench-recorder compares them).
    executor: 'events'
