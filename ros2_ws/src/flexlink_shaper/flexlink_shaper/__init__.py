"""flexlink_shaper: input shaping of motion commands, offline and in the command path.

Public API, by module (import the module you need; this file imports nothing, so that the pure
modules load without rclpy). Dependencies point down the list: a module imports only modules
above it, and `flexlink_common`.

- ``errors``: `ShaperConfigError`, `SampleError`, `TrajectoryError` (all `FlexlinkError`).
- ``validation``: the suite's range checks raising `ShaperConfigError`.
- ``sensitivity``: residual vibration of an impulse sequence and its insensitivity band.
- ``ei``: extra-insensitive shapers (1-3 humps) solved from their defining conditions.
- ``shapers``: `Shaper` (amplitudes, times) and `design_shaper` / `design_multimode` (ZV, ZVD,
  ZVDD, MZV, EI family), `convolve`.
- ``raw_command``: the piecewise-linear model of a sampled command that every filter shares.
- ``frequency_schedule``: `FrequencySchedule`, each mode's frequency against the axial
  acceleration, and `fit_schedule`.
- ``fixed_filter``: `FixedFilter`, the streaming scatter-form filter with bumpless handovers
  between shapers, and `apply` (lfilter style).
- ``batch``: `shape_batch`, a whole trajectory through one shaper (exact fractional delays).
- ``split_correction`` and ``scheduled_filter``: `ScheduledFilter`, impulses timed on the
  fork's phase clock, with the correction of its excitation split's surplus.
- ``velocity_trim``: `VelocityTrim`, the settle trim as a stage composed onto the scheduled
  filter; with it the velocity is exact.
- ``shaping_stream``: `StreamingShaper` (the protocol both filters follow) and `ShapingStream`,
  the node's shaper changed live.
- ``config``: `ShaperConfig`, shaper_node's `PARAMS` table, `build_shaper`.
- ``cdr_accel``: AccelStamped commands read and written in their serialized form.
- ``trajectory_interpolation``, ``trajectory_shaping``, ``trajectory_config``: joint
  trajectories evaluated as joint_trajectory_controller does, shaped exactly, and
  trajectory_shaper_node's table.
- ``shaper_node``, ``trajectory_shaper_node`` (rclpy): the nodes.
"""
