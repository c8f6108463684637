"""trajectory_shaper_node: shapes joint trajectories (joint_trajectory_raw -> joint_trajectory).

Each ``trajectory_msgs/JointTrajectory`` is evaluated as joint_trajectory_controller
interpolates it, its ``shaped_joints`` are shaped exactly (position, velocity and acceleration
of Σ A_i r(t - T_i), :mod:`flexlink_shaper.trajectory_shaping`) and the result is published at
once as a trajectory of points every ``sample_period_s`` carrying positions, velocities and
accelerations of every joint, ending at the input's last waypoint, the shaper's duration
later. Joint names and frame_id are kept; the header stamp too, except that a zero stamp
("start now", as the controller reads it) becomes the node's clock time on arrival, so that
the controller downstream starts the shaped motion on the node's time base (a replacement is
spliced on it). A trajectory that arrives while the previous shaped one still runs replaces
it as the controller would, continuously; the output then starts at the arrival time.

The shaper design parameters are shaper_node's (:mod:`flexlink_shaper.trajectory_config`) and
change live (:class:`flexlink_common.ros_params.LiveParameters`); a change applies to the next
trajectory that starts at rest.

Bad input is refused whole: an empty trajectory, lengths that do not match ``joint_names``, a
non-increasing ``time_from_start``, a non-finite value, values so large that their
interpolation overflows, more than 100,000 waypoints (counted in the serialized message, before
rclpy builds it) or an output longer than 100,000 points, a message that is not a serialized
JointTrajectory, a ``shaped_joints`` name the trajectory lacks, a replacement with other
joints. Each is logged in one line naming the field, counted in ``trajectory_shaper_status``
(flexlink_msgs/ShaperStatus: ``rejected_inputs``, ``last_rejection``; ``accepted_inputs``
counts the shaped ones) and nothing is published from it. The effort field is not carried:
a feed-forward effort belongs to the raw motion.
"""

import array
import dataclasses
from typing import Any

import numpy as np
from flexlink_common import ros_qos as qos
from flexlink_common.ros_executor import run_node
from flexlink_common.ros_logging import node_logger
from flexlink_common.ros_params import LiveParameters, declare_table
from flexlink_common.ros_trajectory import serialized_callback
from flexlink_common.validation import listed_names
from flexlink_msgs.msg import ShaperStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from flexlink_shaper.config import (
    design_damping_ratios,
    design_frequencies_hz,
    design_text,
    import_design_libraries,
)
from flexlink_shaper.errors import FlexlinkError, TrajectoryError
from flexlink_shaper.trajectory_config import (
    PARAMS,
    TrajectoryShaperConfig,
    build_shaper_of,
    check_field,
    config_from_params,
)
from flexlink_shaper.trajectory_shaping import (
    NS_PER_S,
    RawTrajectory,
    ShapedTrajectory,
    TrajectoryShaper,
)

WARN_THROTTLE_S = 2.0


class TrajectoryShaperNode(Node):
    """Shape every trajectory on arrival and publish the shaped one."""

    def __init__(self, **kwargs: Any) -> None:
        """Build the node; ``kwargs`` are rclpy Node's (``namespace``, ``context``, ...)."""
        super().__init__('trajectory_shaper_node', **kwargs)
        import_design_libraries()  # not in the first live change's callback
        self._config = config_from_params(declare_table(self, PARAMS))  # invalid: no start
        self._shaper = build_shaper_of(self._config)
        self._core = TrajectoryShaper()
        self._accepted = self._rejected = 0
        self._last_rejection = ''
        self._frame_id = ''
        profile = qos.command_qos()
        self._pub = self.create_publisher(JointTrajectory, 'joint_trajectory', profile)
        self._status_pub = self.create_publisher(ShaperStatus, 'trajectory_shaper_status',
                                                 profile)
        # serialized: the point count is checked before rclpy builds the message
        self._sub = self.create_subscription(
            JointTrajectory, 'joint_trajectory_raw',
            serialized_callback(self._on_trajectory, self._reject), profile, raw=True)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._status_timer = self._make_status_timer()
        self._params = LiveParameters(self, PARAMS, self._config, _changed, check_field,
                                      self._commit, on_refusal=self._note_refusal)
        self._publish_status()

    def _make_status_timer(self) -> Any:
        return self.create_timer(1.0 / self._config.status_rate_hz, self._publish_status,
                                 clock=self._steady)

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if now_ns == 0:
            self._reject('header.stamp: the node clock reads 0 (use_sim_time and no /clock '
                         'yet), so no trajectory can be timed')
            return
        stamp_ns = msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec
        try:
            raw = RawTrajectory.from_points(
                msg.joint_names, stamp_ns or now_ns,
                [(p.positions, p.velocities, p.accelerations,
                  p.time_from_start.sec * NS_PER_S + p.time_from_start.nanosec)
                 for p in msg.points])
            shaped = self._core.shape(raw, now_ns, self._shaper, self._shaped_mask(raw),
                                      round(self._config.sample_period_s * NS_PER_S))
        except FlexlinkError as err:
            self._reject(str(err))
            return
        self._accepted += 1
        self._frame_id = msg.header.frame_id
        self._pub.publish(_message(shaped, msg.header.frame_id))
        self._publish_status()

    def _shaped_mask(self, raw: RawTrajectory) -> np.ndarray:
        wanted, names = set(self._config.joints), set(raw.joint_names)
        missing = [name for name in self._config.joints if name not in names]
        if missing:
            msg = (f'shaped_joints names {listed_names(missing)}, which the trajectory does not '
                   f'have (joint_names: {listed_names(raw.joint_names)})')
            raise TrajectoryError(msg)
        return np.array([not wanted or name in wanted for name in raw.joint_names])

    def _reject(self, reason: str) -> None:
        self._rejected += 1
        self._last_rejection = f'dropped trajectory: {reason}'
        node_logger(self).warning(f'{self._last_rejection} ({self._rejected} dropped so far)',
                                  throttle_duration_sec=WARN_THROTTLE_S)
        self._publish_status()

    def _note_refusal(self, reason: str) -> None:
        self._last_rejection = reason
        self._publish_status()

    def _commit(self, old: TrajectoryShaperConfig, new: TrajectoryShaperConfig) -> None:
        """Put a validated configuration in force (the post-set step of `LiveParameters`)."""
        self._config, self._shaper = new, build_shaper_of(new)
        if old.status_rate_hz != new.status_rate_hz:
            self.destroy_timer(self._status_timer)
            self._status_timer = self._make_status_timer()
        node_logger(self).info(f'shaper now {design_text(new.shaper_config())}, '
                               f'{self._shaper.duration_s:.3f} s long (from the next '
                               'trajectory that starts at rest)')
        self._publish_status()

    def _publish_status(self) -> None:
        c, shaper = self._config, self._shaper
        design = c.shaper_config()
        status = ShaperStatus(
            shaper_type=c.shaper_type, enabled=c.enabled,
            design_frequencies=list(design_frequencies_hz(design)),
            damping_ratios=list(design_damping_ratios(design)),
            vibration_tolerance=c.vibration_tolerance, amplitudes=shaper.amplitudes.tolist(),
            times=shaper.times_s.tolist(), duration=shaper.duration_s,
            accepted_inputs=self._accepted, rejected_inputs=self._rejected,
            rejected_parameter_changes=self._params.refused,
            last_rejection=self._last_rejection,
            clock_waiting=self.get_clock().now().nanoseconds == 0)
        status.header.stamp = self.get_clock().now().to_msg()
        status.header.frame_id = self._frame_id
        self._status_pub.publish(status)


def _doubles(row: np.ndarray) -> 'array.array[float]':  # subscriptable at run time in 3.12+
    """Return a float64 row as the array.array rclpy stores float64[] fields in (no checks)."""
    out = array.array('d')
    out.frombytes(np.ascontiguousarray(row, dtype=np.float64).tobytes())
    return out


def _message(shaped: ShapedTrajectory, frame_id: str) -> JointTrajectory:
    """Return the JointTrajectory of a shaped trajectory (header stamp: its start)."""
    msg = JointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(shaped.start_ns, NS_PER_S)
    msg.header.frame_id = frame_id
    msg.joint_names = list(shaped.joint_names)
    times = np.divmod(shaped.times_from_start_ns, NS_PER_S)
    points = []
    for p, v, a, sec, nanosec in zip(shaped.positions, shaped.velocities,
                                     shaped.accelerations, times[0].tolist(),
                                     times[1].tolist(), strict=True):
        point = JointTrajectoryPoint()
        point.positions, point.velocities, point.accelerations = (_doubles(p), _doubles(v),
                                                                  _doubles(a))
        point.time_from_start.sec, point.time_from_start.nanosec = sec, nanosec
        points.append(point)
    msg.points = points
    return msg


def _changed(config: TrajectoryShaperConfig, changes: Any) -> TrajectoryShaperConfig:
    """Return `config` with ``changes`` applied, validated (raises ShaperConfigError)."""
    return dataclasses.replace(config, **changes)


def main(args: list[str] | None = None) -> None:
    """Run the node (``ros2 run flexlink_shaper trajectory_shaper_node``)."""
    run_node(TrajectoryShaperNode, 'trajectory_shaper_node', args)
