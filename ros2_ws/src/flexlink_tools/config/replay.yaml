/**:
  ros__parameters:
    # Bag folder to replay (rosbag2, MCAP storage).
    bag: ''
    # Speed factor: 2 replays twice as fast as recorded.
    rate: 1.0
    # Topics to replay, separated by spaces or commas, matched by their last components ('cmd_accel_raw'); empty: all.
    topics: ''
    # Publish every topic in this namespace instead of its recorded one ('/ei': '/zv/cmd_accel_raw' -> '/ei/cmd_accel_raw'); empty: as recorded.
    target_namespace: ''
    # Wait this long for a subscriber on every topic before starting. [s]
    wait_for_subscribers_s: 10.0
    # Publish /clock at this rate of wall time, reading the bag time the replay has reached (as ros2 bag play --clock), for nodes with use_sim_time; 0: none. [Hz]
    clock_rate_hz: 0.0
