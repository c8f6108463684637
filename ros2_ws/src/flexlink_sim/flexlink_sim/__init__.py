"""flexlink_sim: the flexible fork under stamped base commands, and the node that simulates it.

Public API, by module (import the module you need; this file imports nothing, so that the pure
modules load without rclpy):

- ``beam``: `BeamModel`, the assumed-modes model of the fork (natural frequencies, critical
  acceleration, exact `step` and batch `simulate`), with `ModalState` and `SimulationResult`.
- ``beam_spec``: `BeamSpec`, the fork's validated physical description (the paper's defaults),
  and `height_from_kappa_m`.
- ``modes``: `cantilever_beta_l` and `cantilever_mode_shapes`, the clamped-free mode shapes.
- ``modal_matrices``: `ModalMatrices` and `assemble_modal_matrices`, the Rayleigh-Ritz
  matrices of the axially accelerated cantilever.
- ``transition``: `Discretiser`, `Transition` and `propagate`, the exact discretisation for an
  acceleration held over a step.
- ``float_kernels``: `affine_kernel` and `readout_kernel`, the per-step arithmetic in plain
  floats for small states.
- ``command_queue``: `CommandQueue`, the stamped `BaseCommand` queue applied at the stamps
  (zero-order hold, timeout, late and superseded counts).
- ``sim_clock``: `SimClock`, when the simulator steps (real time, lockstep, catch-up).
- ``config``: `SimConfig` and sim_node's `PARAMS` table; `config_from_params`,
  `beam_model_from_config`.
- ``errors``: `BeamConfigError`, `InvalidInputError`, `UnstableLinkError`.
- ``sim_node`` (rclpy): `SimNode`, the ROS node (``ros2 run flexlink_sim sim_node``).
"""
