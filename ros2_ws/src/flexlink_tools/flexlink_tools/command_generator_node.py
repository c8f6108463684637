"""command_generator: publishes an acceleration profile on cmd_accel_raw (a robot controller).

With ``command_type`` it speaks what other controllers send: the profile's velocity (its exact
integral, `flexlink_tools.profiles.Profile.motion_at`) as TwistStamped or Twist on
cmd_vel_raw, sampled on the same grid, or the whole motion as one JointTrajectory on
joint_trajectory_raw, published when the motion would start: header stamp the start time,
a point every 1 / rate_hz from 0 to duration_s with the exact position, velocity and
acceleration of ``axis_joint`` (samples of one C2 motion, so a quintic interpolation through
them follows it).

Samples are stamped on the exact grid ``t_start + k / rate_hz`` of the node's clock (wall time,
or /clock with ``use_sim_time``) and published as soon as the clock reaches them, so a run is
reproducible however the timer callbacks happen to fall. Once the profile is done and the
reliable readers have acknowledged the last sample (`flexlink_common.ros_executor.run_node`'s
hand-over), the process exits with status 0, as a finished ``ros2 run`` program does.
"""

from typing import Any

import numpy as np
from flexlink_common import ros_qos as qos
from flexlink_common.param_table import config_from
from flexlink_common.ros_executor import make_executor, run_node, running
from flexlink_common.ros_logging import node_logger
from flexlink_common.ros_params import declare_table
from geometry_msgs.msg import AccelStamped, Twist, TwistStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.time import Time
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from flexlink_tools.generator_config import PARAMS, GeneratorConfig

NS_PER_S = 1_000_000_000
SPIN_POLL_S = 0.1  # wake-up period of the spin loop, to notice the end [s]
#: Samples of the profile evaluated in one numpy call [-]: numpy's cost per call exceeds its
#: cost per element, and elementwise the values are the same as one sample at a time.
SAMPLE_BLOCK = 1024


class CommandGenerator(Node):
    """Publish the configured profile, then stop."""

    def __init__(self, **kwargs: Any) -> None:
        """Build the node; ``kwargs`` are rclpy Node's (``namespace``, ``context``, ...)."""
        super().__init__('command_generator', **kwargs)
        self._config = config_from(GeneratorConfig, declare_table(self, PARAMS))
        self._profile = self._config.make_profile()
        msg_type, topic = {'accel_stamped': (AccelStamped, 'cmd_accel_raw'),
                           'twist_stamped': (TwistStamped, 'cmd_vel_raw'),
                           'twist': (Twist, 'cmd_vel_raw'),
                           'joint_trajectory': (JointTrajectory, 'joint_trajectory_raw'),
                           }[self._config.command_type]
        self._pub = self.create_publisher(msg_type, topic, qos.command_qos(),
                                          qos_overriding_options=qos.overridable())
        self._period_ns = round(NS_PER_S / self._config.rate_hz)
        self._n_samples = round(self._config.duration_s * self._config.rate_hz) + 1
        if self._config.command_type == 'joint_trajectory':
            self._n_samples = 1  # one message: the whole motion
        self._start_ns: int | None = None
        self._k = 0
        self._block: tuple[int, list[float]] = (-1, [])  # (index, samples) of `_sample`
        # One message of each stamped type, refilled: publish() serialises it at once.
        self._accel_msg = AccelStamped()
        self._twist_msg = TwistStamped()
        self._accel_msg.header.frame_id = self._twist_msg.header.frame_id = 'fork_base'
        # Polled on the wall clock, not on the node's (maybe simulated) clock: a simulator in
        # lockstep holds its time until the first command comes, and a timer on that time
        # would never fire to send it.
        self._timer = self.create_timer(self._period_ns / NS_PER_S, self._tick,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _tick(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if now_ns == 0:  # simulated time not received yet
            return
        if self._start_ns is None:
            if self._pub.get_subscription_count() < self._config.wait_for_subscribers:
                return
            self._start_ns = now_ns + round(self._config.start_delay_s * NS_PER_S)
            node_logger(self).info(
                f'{self._config.profile} to {self._config.accel_mps2} m/s^2 '
                f'at t = {self._start_ns / NS_PER_S:.3f} s')
        while self._k < self._n_samples and self._stamp_ns(self._k) <= now_ns:
            self._publish(self._k)
            self._k += 1
        if self._k >= self._n_samples:
            node_logger(self).info(f'profile done: {self._n_samples} commands published')
            self._timer.cancel()

    @property
    def done(self) -> bool:
        """True once every sample of the profile is published."""
        return self._k >= self._n_samples

    def run(self) -> None:
        """Spin until the profile is done or a stop is requested (run_node then hands over).

        With rclpy's EventsExecutor: the timer and every /clock message wake the node up, and
        the default executor rebuilds its wait set in Python at each wakeup.
        """
        executor = make_executor('events', self.context)
        executor.add_node(self)
        try:
            while running(self.context) and not self.done:
                executor.spin_once(timeout_sec=SPIN_POLL_S)
        finally:
            executor.shutdown()

    def _stamp_ns(self, k: int) -> int:
        start_ns = self._start_ns
        assert start_ns is not None, 'no sample is stamped before _tick fixes the start'
        return start_ns + k * self._period_ns

    def _sample(self, k: int) -> float:
        """Return sample ``k``: the acceleration [m/s^2], or the velocity [m/s] of a twist."""
        index, i = divmod(k, SAMPLE_BLOCK)
        if self._block[0] != index:
            t_s = (index * SAMPLE_BLOCK + np.arange(SAMPLE_BLOCK)) * self._period_ns / NS_PER_S
            values = (self._profile.accel_at(t_s) if self._config.command_type == 'accel_stamped'
                      else self._profile.motion_at(t_s)[0])
            self._block = (index, values.tolist())
        return self._block[1][i]

    def _publish(self, k: int) -> None:
        kind = self._config.command_type
        if kind == 'joint_trajectory':
            self._pub.publish(self._trajectory())
            return
        if kind == 'twist':
            msg = Twist()
            msg.linear.x = self._sample(k)
            self._pub.publish(msg)
            return
        stamped = self._accel_msg if kind == 'accel_stamped' else self._twist_msg
        stamped.header.stamp.sec, stamped.header.stamp.nanosec = divmod(self._stamp_ns(k),
                                                                        NS_PER_S)
        if kind == 'accel_stamped':
            self._accel_msg.accel.linear.x = self._sample(k)
        else:
            self._twist_msg.twist.linear.x = self._sample(k)
        self._pub.publish(stamped)

    def _trajectory(self) -> JointTrajectory:
        """Build the whole motion: a point per period from the start to duration_s."""
        n = round(self._config.duration_s * self._config.rate_hz) + 1
        t_s = np.arange(n) * (self._period_ns / NS_PER_S)
        accel = self._profile.accel_at(t_s)
        velocity, position = self._profile.motion_at(t_s)
        msg = JointTrajectory()
        msg.header.stamp = Time(nanoseconds=self._stamp_ns(0)).to_msg()
        msg.header.frame_id = 'fork_base'
        msg.joint_names = [self._config.axis_joint]
        for k in range(n):
            point = JointTrajectoryPoint()
            point.time_from_start.sec, point.time_from_start.nanosec = divmod(
                k * self._period_ns, NS_PER_S)
            point.positions = [float(position[k])]
            point.velocities = [float(velocity[k])]
            point.accelerations = [float(accel[k])]
            msg.points.append(point)
        return msg


def main(args: list[str] | None = None) -> None:
    """Publish the profile, then exit (``ros2 run flexlink_tools command_generator``)."""
    run_node(CommandGenerator, 'command_generator', args, run=CommandGenerator.run)
