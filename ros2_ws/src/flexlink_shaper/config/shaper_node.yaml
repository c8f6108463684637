/**:
  ros__parameters:
    # Shaper kind, applied to every mode; custom: the impulse sequence custom_amplitudes at custom_times_s, as is.
    shaper_type: 'ei2'
    # Natural frequency of each mode to cancel (not used by custom). [Hz]
    frequencies_hz: [1.46]
    # Damping ratio of each mode, or one value for all (not used by custom).
    damping_ratios: [0.0]
    # EI-family residual-vibration tolerance (hump height).
    vibration_tolerance: 0.05
    # With shaper_type custom: the amplitude of each impulse (unity gain keeps the final value of a command).
    custom_amplitudes: [1.0]
    # With shaper_type custom: the time of each impulse. [s]
    custom_times_s: [0.0]
    # Shape commands; false passes them through (bumpless switch).
    enabled: true
    # Time the impulses by the phase the fork turns at the frequencies of the schedule (flexlink_shaper.scheduled_filter); false: a fixed shaper.
    schedule: false
    # Accelerations of the frequency schedule table. [m/s^2]
    schedule_accelerations_mps2: [-48.0, -24.0, 0.0, 24.0, 48.0]
    # Frequency schedule, row-major: entry i * n_modes + j is mode j + 1 at schedule_accelerations_mps2[i]. [Hz]
    schedule_frequencies_hz: [1.787, 1.632, 1.461, 1.266, 1.035]
    # On the schedule, keep the velocity exact: correct the excitation split's surplus and trim what is left once the output settles (flexlink_shaper.velocity_trim); false: less residual, but the velocity is off after a move (0.3 % on the paper's Fig. 7 trapezoid, up to 9 % on hard moves).
    schedule_velocity_trim: true
    # A shaper lasting longer than this is refused. [s]
    # max_delay_s: 5.0  (read-only: set at start-up)
    # Rate of the shaped output while the input is silent (tail). [Hz]
    output_rate_hz: 100.0
    # Larger sample gaps are steps, smaller ones ramps. [s]
    max_interp_gap_s: 0.05
    # Queue depth of the command topics (a change re-creates them). [messages]
    qos_depth: 4000
    # Rate of the shaper_status messages. [Hz]
    status_rate_hz: 1.0
    # Commands stamped further than this from the node's clock, ahead or behind, are dropped (another time base, or a fault); 0: no check. [s]
    stamp_tolerance_s: 1.0
    # Commands with a component of larger magnitude are dropped (in the unit of the command), so that no shaped value can overflow.
    max_abs_command: 1000000.0
    # After this many consecutive commands stamped before the last accepted one, the stream has a new time base (a controller restart): the node continues on it, bumplessly; 0: never. [messages]
    time_base_reset_count: 10
    # rclpy executor that spins the node (see scripts/bench_shaper.py).
    # executor: 'events'  (read-only: set at start-up)
    # Message the node shapes: accel_stamped (geometry_msgs/AccelStamped, cmd_accel_raw -> cmd_accel), twist_stamped (geometry_msgs/TwistStamped, cmd_vel_raw -> cmd_vel), twist (geometry_msgs/Twist, cmd_vel_raw -> cmd_vel, stamped on arrival), float64_multi_array (std_msgs/Float64MultiArray, commands_raw -> commands, stamped on arrival; the first message fixes the length, at most 1024 entries).
    # command_type: 'accel_stamped'  (read-only: set at start-up)
    # Channels to shape, separated by commas or spaces: 'linear.x angular.z' for the twist and accel types, indices into data ('0 2') for arrays; empty: every channel. The others carry the newest input's value at every output stamp (the raw command held).
    # shaped_channels: ''  (read-only: set at start-up)
