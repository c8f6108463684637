/**:
  ros__parameters:
    # Fork length L from the clamped base to the free tip. [m]
    length_m: 1.8
    # Section width b. [m]
    width_m: 0.08
    # Section height h; 0.0 derives it from kappa. [m]
    height_m: 0.0
    # Deflection ratio: static self-weight tip sag / L (paper eq. 30); used if height_m = 0.
    kappa: 0.1
    # Young's modulus E. [Pa]
    youngs_modulus_pa: 69000000000.0
    # Density of the fork material. [kg/m^3]
    density_kgpm3: 2770.0
    # Gravitational acceleration (lateral load). [m/s^2]
    gravity_mps2: 9.81
    # Panel mass carried by this fork, uniform on [payload_start_m, L]. [kg]
    payload_kg: 0.0
    # Inner end of the payload; must be < length_m if payload_kg > 0. [m]
    payload_start_m: 0.9
    # Number of assumed cantilever modes.
    # num_modes: 2  (read-only: set at start-up)
    # Modal damping ratio per mode, or one value for all.
    modal_damping_ratios: [0.01]
    # Extra rigid mass of the carriage moving with the base. [kg]
    base_mass_kg: 0.0
    # Simulation step and link_state publication rate. [Hz]
    # publish_rate_hz: 500.0  (read-only: set at start-up)
    # Without a command for this long, the base acceleration is 0. [s]
    command_timeout_s: 0.1
    # The physics runs this far behind the published clock, so that stamped commands arrive before their stamp is simulated; live (a raise holds the physics, a cut lets it catch up; the published clock never runs back). [s]
    input_delay_s: 0.01
    # Simulated seconds per wall-clock second.
    real_time_factor: 1.0
    # Commands with a larger |acceleration| are dropped as absurd. [m/s^2]
    max_abs_accel_mps2: 50.0
    # Publish simulated time on /clock.
    # publish_clock: false  (read-only: set at start-up)
    # With publish_clock: simulate no further than the newest command stamp (waiting for the first one as long as it takes), so that the run does not depend on the machine speed.
    # lockstep: false  (read-only: set at start-up)
    # Wall time without a new command, once commands came, after which lockstep lets the simulation run on (the stream has ended). [s]
    lockstep_timeout_s: 0.5
    # Rate of /clock in simulated time with publish_clock; timers on simulated time fire at this resolution. [Hz]
    # clock_rate_hz: 100.0  (read-only: set at start-up)
    # Commands stamped further than this from the node's clock, ahead or behind, are dropped (another time base, or a fault); 0: no check. [s]
    stamp_tolerance_s: 1.0
    # Axial command the node takes: accel_stamped (cmd_accel, linear.x), twist_stamped (cmd_vel, linear.x differentiated: the finite difference of consecutive stamped velocities, applied over the interval between them), joint_trajectory (joint_trajectory, trajectory_msgs/JointTrajectory: the accelerations of axis_joint at each point's time_from_start after the header stamp, each held to the next).
    # command_type: 'accel_stamped'  (read-only: set at start-up)
    # Joint of a joint_trajectory that is the fork's axis.
    # axis_joint: 'fork_axis'  (read-only: set at start-up)
