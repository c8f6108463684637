"""flexlink_common: what every flexlink package shares, and nothing package-specific.

Public API, by module (import the module you need; this file imports nothing, so that the pure
modules load without rclpy):

- ``errors``: `FlexlinkError`, the root of every flexlink error, and `ConfigError`.
- ``validation``: `Bounds`, the one range type, and the checks `finite_float`, `checked`,
  `checked_int`, `checked_sequence`, `broadcast`.
- ``param_table``: `ParamSpec`, one row of a node's parameter table, and what derives from a
  table (defaults, bounds checks, parameter files, README tables, `config_from`).
- ``executor_names``: the values of a node's ``executor`` parameter.
- ``cdr``: serialized messages read without rclpy: byte order, strings, and the point count of
  a JointTrajectory (`trajectory_points`, `MAX_TRAJECTORY_POINTS`).
- ``ros_params`` (rclpy): declaring a table and `LiveParameters`, validated live changes.
- ``ros_qos`` (rclpy): the QoS profiles and overrides of the nodes' topics.
- ``ros_executor`` (rclpy): building an executor and the nodes' ``main()`` idiom.
- ``ros_node_thread`` (rclpy): `NodeThread`, a node run in a thread of this process the way
  its executable runs it, with a child process's surface.
- ``ros_logging`` (rclpy): `node_logger`, a node's logger through a call mypy can check.
- ``ros_trajectory`` (rclpy): `read_trajectory`, a serialized trajectory refused before rclpy
  builds it if it is huge or broken, and `serialized_callback`, a raw subscription's callback
  on it.
"""
