/**:
  ros__parameters:
    # Acceleration profile.
    profile: 'ramp-hold'
    # Plateau acceleration, > 0 toward the tip. [m/s^2]
    accel_mps2: 10.576
    # Ramp duration (0: steps). [s]
    ramp_s: 1.0
    # Plateau duration of the trapezoid. [s]
    hold_s: 1.0
    # How many times the trapezoid repeats. [moves]
    moves: 1
    # Start-to-start time of repeated moves (moves > 1). [s]
    move_period_s: 10.0
    # Publication rate of cmd_accel_raw. [Hz]
    rate_hz: 100.0
    # Time from the first clock reading to the start of the motion. [s]
    start_delay_s: 0.5
    # Publishing stops this long after the start of the motion. [s]
    duration_s: 15.0
    # The motion starts (start_delay_s later) once cmd_accel_raw has this many subscribers, so that none misses its beginning. [subscribers]
    wait_for_subscribers: 0
    # accel_stamped: AccelStamped on cmd_accel_raw, linear.x the profile; twist_stamped, twist: TwistStamped / Twist on cmd_vel_raw, linear.x the profile's exact integral; joint_trajectory: one JointTrajectory of the whole motion on joint_trajectory_raw, a point every 1 / rate_hz with the position, velocity and acceleration of axis_joint.
    command_type: 'accel_stamped'
    # The fork's axial joint in a joint_trajectory.
    axis_joint: 'fork_axis'
