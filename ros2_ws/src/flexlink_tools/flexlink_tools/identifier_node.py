"""identifier_node: the fork's modes from the free vibration after every move; optional retune.

Subscribes the shaped command ``cmd_accel`` (the end of each move), the signal (``link_state``'s
tip deflection, or one axis of a ``sensor_msgs/Imu`` on ``imu_topic``) and ``shaper_status``
(the design in force). Each free-vibration window (:mod:`flexlink_tools.move_windows`) is
identified (:mod:`flexlink_tools.window_fit`) and reported on ``modal_estimate``, accepted or
with the reason it was not. With ``auto_retune``, trusted estimates go through the hysteresis
of :mod:`flexlink_tools.retune_policy`; a retune sets ``frequencies_hz`` and ``damping_ratios``
of ``shaper_node`` in one ``set_parameters_atomically`` request, never while one is pending;
one unanswered for ``retune_timeout_s`` (steady time: the middleware can lose an answer) is
given up with a warning, so a lost answer never stops the retunes.
"""

from typing import Any

from flexlink_common import ros_qos as qos
from flexlink_common.param_table import config_from
from flexlink_common.ros_executor import run_node
from flexlink_common.ros_logging import node_logger
from flexlink_common.ros_loss import LossWatch
from flexlink_common.ros_params import LiveParameters, declare_table
from flexlink_msgs.msg import LinkState, ModalEstimate, ShaperStatus
from flexlink_shaper import cdr_accel
from geometry_msgs.msg import AccelStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.task import Future
from rclpy.time import Time
from sensor_msgs.msg import Imu

from flexlink_tools.identifier_config import PARAMS, IdentifierConfig, changed, check_field
from flexlink_tools.move_windows import MoveWindows, Window
from flexlink_tools.retune_policy import History, ShaperDesign, decide
from flexlink_tools.window_fit import identify

NS_PER_S = 1_000_000_000
WARN_THROTTLE_S = 2.0


def _stamp_s(sec: int, nanosec: int) -> float:
    return float(sec + nanosec / NS_PER_S)


class IdentifierNode(Node):
    """Cut, identify and report every window; retune the shaper when the policy says so."""

    def __init__(self, **kwargs: Any) -> None:
        """Build the node; ``kwargs`` are rclpy Node's (``namespace``, ``context``, ...)."""
        super().__init__('identifier_node', **kwargs)
        # What the first window's fit imports (flexlink_tools.identification defers it, for
        # the CLIs): ~1 s of import in a subscription callback would back up the queues of a
        # fast stream (link_state at 10x real time fills queue_depth in 0.2 s); at start it
        # costs nothing that matters.
        import scipy.linalg
        import scipy.optimize  # noqa: F401

        config = config_from(IdentifierConfig, declare_table(self, PARAMS))  # invalid: no start
        self.executor_name = config.executor  # run_node spins the node with it
        self._windows = MoveWindows(config.window)
        self._design: ShaperDesign | None = None
        self._history: History = ()
        self._pending: Future | None = None  # the retune request in flight
        self._counts = {'windows': 0, 'rejected': 0, 'lost': 0, 'retunes': 0}
        self._pub = self.create_publisher(ModalEstimate, 'modal_estimate', qos.command_qos())
        depth = qos.command_qos(config.queue_depth)
        self._lost_by_topic = {'signal': 0, 'cmd_accel': 0}  # middleware totals
        self._loss = LossWatch(self)
        if config.imu_topic:
            self._signal = f'imu.linear_acceleration.{config.imu_axis}'
            signal = self.create_subscription(Imu, config.imu_topic, self._on_imu, depth)
        else:
            self._signal = 'tip_deflection'
            signal = self.create_subscription(LinkState, 'link_state', self._on_link_state,
                                              depth, raw=True)
        self._loss.watch(signal, lambda n: self._on_lost('signal', n))
        # Both taken serialized (`_on_command`): what the windows need is at fixed offsets.
        commands = self.create_subscription(AccelStamped, 'cmd_accel', self._on_command, depth,
                                            raw=True)
        self._loss.watch(commands, lambda n: self._on_lost('cmd_accel', n))
        self.create_subscription(ShaperStatus, 'shaper_status', self._on_status, 10)
        self._client = AsyncParameterClient(self, config.shaper_node)
        # started with each request, stopped by its answer: steady time, since how long an
        # answer takes has nothing to do with the ROS time of the inputs
        self._answer_watch = self.create_timer(
            config.retune_timeout_s, self._give_up, clock=Clock(clock_type=ClockType.STEADY_TIME),
            autostart=False)
        self._params = LiveParameters(self, PARAMS, config, changed, check_field,
                                      lambda old, new: None)

    @property
    def config(self) -> IdentifierConfig:
        """The parameters in force."""
        return self._params.config

    # ------------------------------------------------------------------ inputs
    def _on_command(self, data: bytes) -> None:
        """Take a serialized AccelStamped: its stamp and ``accel.linear.x``.

        Read with `flexlink_shaper.cdr_accel`, not through an rclpy message object, whose
        construction (every field through a property setter) costs more than the window
        bookkeeping. LinkState starts with the same layout: a header, then six float64,
        ``tip_deflection`` the fifth.
        """
        parsed = self._parse(data)
        if parsed is not None:
            self._handle(self._windows.add_command(parsed[0], parsed[1][0]))

    def _on_link_state(self, data: bytes) -> None:
        """Take a serialized LinkState: its stamp and ``tip_deflection`` (`_on_command`)."""
        parsed = self._parse(data)
        if parsed is not None:
            self._handle(self._windows.add_sample(parsed[0], parsed[1][4]))

    def _parse(self, data: bytes) -> tuple[float, tuple[float, ...]] | None:
        """Return (stamp [s], the six float64) of a serialized message; None: counted bad.

        Bad: bytes that are not the type, or a stamp ROS time cannot hold (`_no_ros_time`).
        """
        fields = cdr_accel.parse(data)
        if fields is None or self._no_ros_time(fields[0], fields[1]):
            self._windows.bad_inputs += 1
            return None
        sec, nanosec, _, values = fields
        return _stamp_s(sec, nanosec), values

    def _on_imu(self, msg: Imu) -> None:
        stamp = msg.header.stamp
        if self._no_ros_time(stamp.sec, stamp.nanosec):
            self._windows.bad_inputs += 1
            return
        value = getattr(msg.linear_acceleration, self.config.imu_axis)
        self._handle(self._windows.add_sample(_stamp_s(stamp.sec, stamp.nanosec), value))

    def _no_ros_time(self, sec: int, nanosec: int) -> bool:
        """Tell whether a stamp lies where ROS time cannot, and warn (throttled) if so.

        A stamp's int32 ``sec`` may be negative and its ``nanosec`` 1 s or more, but ROS time
        lies in [0, `cdr_accel.MAX_STAMP_NS`] (rclpy and rclcpp refuse others), so a window of
        such inputs could not be reported: they are bad inputs.
        """
        if 0 <= sec * NS_PER_S + nanosec <= cdr_accel.MAX_STAMP_NS:
            return False
        node_logger(self).warning(
            f'input dropped: stamped {sec} s + {nanosec} ns, outside [0, 2^31) s where ROS '
            f'time lies ({self._windows.bad_inputs + 1} bad inputs so far)',
            throttle_duration_sec=WARN_THROTTLE_S)
        return True

    def destroy_node(self) -> None:
        """Destroy the lost-message watch's events, then the node (run_node calls this)."""
        self._loss.destroy()
        super().destroy_node()  # type: ignore[no-untyped-call]  # rclpy leaves it unannotated

    def _on_lost(self, topic: str, total: int) -> None:
        new = total - self._lost_by_topic[topic]
        if new > 0:
            self._lost_by_topic[topic] = total
            self._counts['lost'] += new
            self._windows.note_lost(new)

    def _on_status(self, msg: ShaperStatus) -> None:
        if self._pending is not None:
            return  # the reply of the request in flight says what is in force
        design = ShaperDesign(msg.shaper_type, tuple(msg.design_frequencies),
                              tuple(msg.damping_ratios), msg.vibration_tolerance,
                              msg.enabled and not msg.scheduled)
        fault = design.fault()
        if fault:  # the shaper's state is unknown: nothing is weighed until a usable one
            self._design = None
            node_logger(self).warning(f'shaper_status not used: {fault}',
                                      throttle_duration_sec=WARN_THROTTLE_S)
            return
        self._design = design

    # ------------------------------------------------------------------ windows
    def _handle(self, windows: list[Window]) -> None:
        for window in windows:
            self._report(window)

    def _report(self, window: Window) -> None:
        cfg = self.config
        self._counts['windows'] += 1
        fit, reason = None, window.rejection
        if not reason:
            fit, reason = identify(window.time_s, window.values, cfg.n_modes, cfg.min_quality,
                                   cfg.max_frequency_rel_std)
        msg = ModalEstimate(signal=self._signal, accepted=not reason, rejection=reason)
        msg.header.stamp = Time(nanoseconds=round(window.end_s * NS_PER_S)).to_msg()
        msg.header.frame_id = 'fork_base'
        msg.window_start = Time(nanoseconds=round(window.start_s * NS_PER_S)).to_msg()
        msg.window_end = msg.header.stamp
        if window.values.size:
            msg.peak_to_peak = float(window.values.max() - window.values.min())
        if fit is not None:
            msg.quality = fit.quality
        if reason:
            self._counts['rejected'] += 1
            node_logger(self).warning(
                f'window {window.start_s:.3f} s to {window.end_s:.3f} s not used '
                f'({self._counts["rejected"]} so far): {reason}')
        elif fit is not None:
            msg.frequencies = list(fit.frequencies_hz)
            msg.damping_ratios = list(fit.damping_ratios)
            msg.frequency_std, msg.damping_ratio_std = (list(fit.frequency_std_hz),
                                                        list(fit.damping_std))
            msg.moves_used, msg.retuned = self._consider(fit.frequencies_hz, fit.damping_ratios)
        msg.windows, msg.rejected_windows = self._counts['windows'], self._counts['rejected']
        msg.bad_samples, msg.lost_messages = self._windows.bad_inputs, self._counts['lost']
        msg.retunes = self._counts['retunes']
        self._pub.publish(msg)

    # ------------------------------------------------------------------ retune
    def _consider(self, freqs: tuple[float, ...], dampings: tuple[float, ...]) -> tuple[int, bool]:
        """Run the policy on a trusted estimate; start a retune if it decides so."""
        if self._design is None:
            node_logger(self).info('estimate not weighed: no usable shaper_status seen yet',
                                   throttle_duration_sec=WARN_THROTTLE_S)
            return 0, False
        decision, self._history = decide(self._history, self._design, freqs, dampings,
                                         self.config.policy)
        node_logger(self).info(f'estimate {freqs} Hz, zeta {dampings}: {decision.reason}')
        if not (decision.retune and self.config.auto_retune) or self._pending is not None:
            return decision.moves_used, False
        if not self._client.services_are_ready():
            node_logger(self).warning(f'retune skipped: the parameter services of '
                                      f'{self.config.shaper_node} are not available')
            return decision.moves_used, False
        new = ShaperDesign(self._design.shaper_type, decision.frequencies_hz,
                           decision.damping_ratios, self._design.vibration_tolerance)
        self._pending = self._client.set_parameters_atomically(
            [Parameter('frequencies_hz', Parameter.Type.DOUBLE_ARRAY, list(new.frequencies_hz)),
             Parameter('damping_ratios', Parameter.Type.DOUBLE_ARRAY, list(new.damping_ratios))],
            callback=lambda future: self._retuned(future, new))
        self._answer_watch.reset()
        return decision.moves_used, True

    def _give_up(self) -> None:
        """Cancel the request in flight: no answer came within ``retune_timeout_s``.

        Cancelling runs its done callbacks at once: the client forgets the request (an answer
        that still comes is dropped) and `_retuned` reports it.
        """
        self._answer_watch.cancel()
        if self._pending is not None:
            self._pending.cancel()

    def _retuned(self, future: Future, new: ShaperDesign) -> None:
        # only the request in flight calls this: once given up, the client drops its answer
        self._pending = None
        self._answer_watch.cancel()
        if future.cancelled():
            node_logger(self).warning(
                f'retune of {self.config.shaper_node} given up: no answer in '
                f'{self.config.retune_timeout_s:g} s; shaper_status is weighed again and the '
                f'next estimate may retune')
            return
        result = future.result()
        if result is not None and result.result.successful:
            self._counts['retunes'] += 1
            self._design = new
            node_logger(self).info(f'retuned {self.config.shaper_node}: frequencies_hz '
                                   f'{list(new.frequencies_hz)}, damping_ratios '
                                   f'{list(new.damping_ratios)}')
        else:
            reason = 'no reply' if result is None else result.result.reason
            node_logger(self).warning(f'retune of {self.config.shaper_node} refused: {reason}')


def main(args: list[str] | None = None) -> None:
    """Run identifier_node (``ros2 run flexlink_tools identifier_node``)."""
    run_node(IdentifierNode, 'identifier_node', args)
