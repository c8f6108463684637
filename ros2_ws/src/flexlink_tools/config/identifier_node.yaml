/**:
  ros__parameters:
    # sensor_msgs/Imu topic of a tip accelerometer to identify from; empty: the tip deflection of link_state.
    # imu_topic: ''  (read-only: set at start-up)
    # Axis of the accelerometer across the fork (linear_acceleration.<axis>).
    # imu_axis: 'z'  (read-only: set at start-up)
    # Modes to identify in each window. [modes]
    # n_modes: 1  (read-only: set at start-up)
    # Free vibration used after the end of each move. [s]
    # window_s: 8.0  (read-only: set at start-up)
    # Shortest usable window when the next move cuts it. [s]
    # min_window_s: 3.0  (read-only: set at start-up)
    # A shaped command with |a| at or below this is at rest (a move has ended). [m/s^2]
    # rest_accel_mps2: 1e-06  (read-only: set at start-up)
    # A sample interval longer than this many median intervals is a gap.
    # max_gap_factor: 3.0  (read-only: set at start-up)
    # This many consecutive samples at the extreme are a clipped signal. [samples]
    # clip_samples: 3  (read-only: set at start-up)
    # Less peak-to-peak in a window is no free vibration (signal unit: m, or m/s^2 with imu_topic).
    # min_peak_to_peak: 1e-05  (read-only: set at start-up)
    # Smallest R^2 of the fit of a trusted window.
    # min_quality: 0.9  (read-only: set at start-up)
    # Largest standard error of a trusted frequency, relative to it.
    # max_frequency_rel_std: 0.02  (read-only: set at start-up)
    # Set shaper_node's frequencies_hz and damping_ratios (atomically) when the policy decides.
    auto_retune: false
    # Node whose parameters are set; relative names resolve in this namespace.
    # shaper_node: 'shaper_node'  (read-only: set at start-up)
    # Dead band: fraction of the shaper's insensitivity half band an estimate must leave.
    band_fraction: 0.5
    # Consecutive agreeing estimates outside the dead band a retune needs. [moves]
    consistent_moves: 2
    # Residual vibration level that defines the insensitivity band.
    band_tolerance: 0.05
    # Largest damping ratio set on the shaper.
    max_damping_ratio: 0.3
    # A retune request unanswered this long (steady time) is given up: the next estimate may send another, and shaper_status is weighed again. [s]
    # retune_timeout_s: 10.0  (read-only: set at start-up)
    # Subscription queue depth of the signal and command topics. [messages]
    # queue_depth: 1000  (read-only: set at start-up)
    # rclpy executor that spins the node.
    # executor: 'events'  (read-only: set at start-up)
