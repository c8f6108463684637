"""shaper_node: input-shapes acceleration commands (cmd_accel_raw -> cmd_accel).

All six components of each ``geometry_msgs/AccelStamped`` are shaped by the streaming
scatter-form filter of :mod:`flexlink_shaper.filter`. Each input is answered at once with the
shaped value at its stamp (same header). After the input stops or goes sparse, the shaped tail
keeps coming at ``output_rate_hz``, stamped on the input's time base (last input stamp plus the
clock time elapsed since it arrived), until the output is constant. The tail starts once no
input has arrived for ``max_interp_gap_s`` (the gap beyond which the filter treats the input as
a staircase): before that the next sample of a dense stream, or a backlog queued while the node
was starved of CPU, may still come, and tail samples computed without it would be stale. The
samples the tail then owes go out at once, so a sparse controller's staircase reaches the robot
at most ``max_interp_gap_s`` late. Tail samples are provisional: if an input arrives after tail
samples stamped later than it (the node was stalled longer than that), it is still answered at
its own stamp and the tail restarts from it; a consumer that queues commands by stamp, such as
sim_node, lets a command supersede the queued ones stamped at or after it.

Parameters (:data:`flexlink_shaper.config.PARAMS`) change live, several at once atomically: the
on-set callback validates the combination through the core and refuses it with the core's
reason; the post-set callback swaps the new shaper in with the filter's bumpless handover.
With ``schedule`` the shaper runs on the fork's phase clock (:mod:`flexlink_shaper.scheduled`),
advanced by every output; commands outside the schedule's table are warned about (throttled).

Bad input is never propagated: non-finite components, duplicate or out-of-order stamps are
dropped, counted and warned about (throttled); an unset (zero) stamp is replaced by the arrival
time on the clock, with a warning.
"""

import dataclasses

from rclpy.node import Node
from rclpy.parameter import Parameter
from rcl_interfaces.msg import SetParametersResult

from flexlink_msgs.msg import ShaperStatus
from flexlink_shaper import ros_qos as qos
from flexlink_shaper.config import build_schedule, build_shaper, config_from_params
from flexlink_shaper.config import design_frequencies_hz, PARAMS, ShaperConfig
from flexlink_shaper.errors import FlexlinkError
from flexlink_shaper.stream import ShapingStream
from flexlink_shaper.ros_executor import run_node
from flexlink_shaper.ros_params import changes, declare_table
from geometry_msgs.msg import AccelStamped

NS_PER_S = 1_000_000_000
N_CHANNELS = 6  # linear x, y, z and angular x, y, z of geometry_msgs/Accel
WARN_THROTTLE_S = 2.0


def _to_ns(stamp) -> int:
    return stamp.sec * NS_PER_S + stamp.nanosec


class ShaperNode(Node):
    """Shape every command and keep publishing the shaped tail."""

    def __init__(self) -> None:
        super().__init__('shaper_node')
        self._config = config_from_params(declare_table(self, PARAMS))  # invalid: no start
        self._filter = ShapingStream(build_shaper(self._config), N_CHANNELS,
                                     schedule=build_schedule(self._config),
                                     max_interp_gap_s=self._config.max_interp_gap_s,
                                     velocity_trim=self._config.schedule_velocity_trim)
        self._accepted = self._rejected = self._rejected_params = self._clamped = 0
        self._last_rejection = ''
        self._frame_id = ''
        self._input_ns: int | None = None  # newest input stamp
        self._input_clock_ns = 0  # clock time when it arrived
        self._output_ns = 0  # stamp of the last output: the tail continues after it
        self._status_pub = self.create_publisher(ShaperStatus, 'shaper_status',
                                                 qos.command_qos())
        self._out = AccelStamped()
        self._pub = self._sub = self._tail_timer = self._status_timer = None
        self._open_topics()
        self._start_timers()
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._commit)
        self._publish_status()

    @property
    def executor_name(self) -> str:
        """The ``executor`` parameter: which executor main() spins the node with."""
        return self._config.executor

    def _open_topics(self) -> None:
        if self._pub is not None:
            self.destroy_publisher(self._pub)
        if self._sub is not None:
            self.destroy_subscription(self._sub)
        profile = qos.command_qos(self._config.qos_depth)
        self._pub = self.create_publisher(AccelStamped, 'cmd_accel', profile)
        self._sub = self.create_subscription(AccelStamped, 'cmd_accel_raw', self._on_command,
                                             profile)

    def _start_timers(self) -> None:
        for timer in (self._tail_timer, self._status_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._tail_timer = self.create_timer(1.0 / self._config.output_rate_hz, self._on_tail)
        self._status_timer = self.create_timer(1.0 / self._config.status_rate_hz,
                                               self._publish_status)

    # ------------------------------------------------------------------ commands
    def _on_command(self, msg: AccelStamped) -> None:
        now_ns = self.get_clock().now().nanoseconds
        stamp_ns = _to_ns(msg.header.stamp)
        if stamp_ns == 0:
            stamp_ns = now_ns
            self.get_logger().warning('command with an unset stamp: using its arrival time',
                                      throttle_duration_sec=WARN_THROTTLE_S)
        a = msg.accel
        sample = (a.linear.x, a.linear.y, a.linear.z, a.angular.x, a.angular.y, a.angular.z)
        try:
            self._filter.push(stamp_ns / NS_PER_S, sample)
        except FlexlinkError as err:
            self._reject(f'dropped command: {err}')
            return
        self._accepted += 1
        self._frame_id = msg.header.frame_id
        self._input_ns, self._input_clock_ns = stamp_ns, now_ns
        self._publish(stamp_ns)

    def _on_tail(self) -> None:
        if self._input_ns is None:
            return
        silent_ns = self.get_clock().now().nanoseconds - self._input_clock_ns
        if silent_ns < self._config.max_interp_gap_s * NS_PER_S:
            return
        now_ns = self._input_ns + silent_ns
        period_ns = round(NS_PER_S / self._config.output_rate_hz)
        end_ns = self._filter.tail_end_s * NS_PER_S + period_ns
        next_ns = self._output_ns + period_ns
        while next_ns <= now_ns and next_ns <= end_ns:
            self._publish(next_ns)
            next_ns += period_ns

    def _publish(self, stamp_ns: int) -> None:
        y = self._filter.output(stamp_ns / NS_PER_S)  # on a schedule this advances the clock
        if self._filter.n_clamped > self._clamped:
            self._clamped = self._filter.n_clamped
            self.get_logger().warning(
                f'command outside the frequency schedule ({self._clamped} so far): its '
                'frequencies are held at the table ends', throttle_duration_sec=WARN_THROTTLE_S)
        msg = self._out  # one message, refilled: this runs for every input at up to 1 kHz
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, NS_PER_S)
        msg.header.frame_id = self._frame_id
        lin, ang = msg.accel.linear, msg.accel.angular
        lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = y.tolist()
        self._pub.publish(msg)
        self._output_ns = stamp_ns

    def _reject(self, reason: str) -> None:
        self._rejected += 1
        self._last_rejection = reason
        self.get_logger().warning(f'{reason} ({self._rejected} dropped so far)',
                                  throttle_duration_sec=WARN_THROTTLE_S)

    # ------------------------------------------------------------------ parameters
    def _candidate(self, params: list[Parameter]) -> ShaperConfig:
        return dataclasses.replace(self._config, **changes(PARAMS, params))

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        try:
            self._candidate(params)
        except FlexlinkError as err:
            self._rejected_params += 1
            self._last_rejection = f'parameter change refused: {err}'
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _commit(self, params: list[Parameter]) -> None:
        old, self._config = self._config, self._candidate(params)
        if old == self._config:
            return
        now_s = max(self._filter.last_stamp_s, self._output_ns / NS_PER_S)
        self._filter.change(build_shaper(self._config), build_schedule(self._config), now_s)
        self._filter.max_interp_gap_s = self._config.max_interp_gap_s
        self._filter.velocity_trim = self._config.schedule_velocity_trim
        if old.qos_depth != self._config.qos_depth:
            self._open_topics()
        if (old.output_rate_hz, old.status_rate_hz) != (self._config.output_rate_hz,
                                                        self._config.status_rate_hz):
            self._start_timers()
        self.get_logger().info(f'shaper now {self._config.shaper_type} at '
                               f'{list(self._config.frequencies_hz)} Hz'
                               f"{' on the schedule' if self._filter.scheduled else ''}, "
                               f'{self._filter.shaper.duration_s:.3f} s long')
        self._publish_status()

    def _publish_status(self) -> None:
        shaper, c = self._filter.shaper, self._config
        status = ShaperStatus(
            shaper_type=c.shaper_type, enabled=c.enabled,
            design_frequencies=list(design_frequencies_hz(c)),
            damping_ratios=list(c.damping_ratios), vibration_tolerance=c.vibration_tolerance,
            amplitudes=shaper.amplitudes.tolist(), times=shaper.times_s.tolist(),
            duration=shaper.duration_s, accepted_inputs=self._accepted,
            rejected_inputs=self._rejected, rejected_parameter_changes=self._rejected_params,
            last_rejection=self._last_rejection, scheduled=self._filter.scheduled,
            scheduled_frequencies=self._filter.frequencies_now_hz.tolist(),
            clamped_commands=self._clamped, velocity_trims=self._filter.n_trims)
        status.header.stamp = self.get_clock().now().to_msg()
        status.header.frame_id = self._frame_id
        self._status_pub.publish(status)


def main(args: list[str] | None = None) -> None:
    run_node(ShaperNode, 'shaper_node', args)
