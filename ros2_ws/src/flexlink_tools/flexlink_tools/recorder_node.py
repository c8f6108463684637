"""recorder: records topics to a rosbag2 bag (MCAP storage) from raw subscriptions.

Each topic is subscribed when a publisher of it appears in the graph, with the type and QoS that
publishers offer: reliable when they all are (flexlink's link_state and commands are), so the
recorder loses nothing a reliable writer can resend. Callbacks get the CDR bytes that rclpy
received, which go into the bag unchanged, logged at the receive time on the node's clock. With
``use_sim_time`` that clock moves in /clock steps; the log time is then the node's clock
extrapolated between the steps along the steady clock and kept monotonic
(:class:`~flexlink_tools.log_clock.LogClock` has the rule), so that a 500 Hz topic on a 50 Hz
/clock is not logged as a staircase of equal times. :class:`~flexlink_tools.bag_writer.BagWriter`
flushes at least every ``flush_period_s``; SIGINT/SIGTERM close the bag with its summary.

Loss is counted: every subscription's rmw ``RMW_EVENT_MESSAGE_LOST`` total is polled
(:class:`~flexlink_common.ros_loss.LossWatch` says why not through an event callback;
:class:`~flexlink_tools.loss_tally.LossTally` says what the total covers).
The totals are in the one-line summary logged at the end and in ``metadata.yaml``:
``custom_data`` ``messages_lost`` (all topics) and ``messages_lost_by_topic`` (a JSON object of
topic name to count).

A write that fails (a full disk) ends the recorder at once with exit status 1 and one line
naming the file, the cause, what is on disk and ``bag-recover``, which completes the bag with
every message flushed before the failure.

Executor choice (``executor``), measured with scripts/bench_recorder.py: two command_generator
processes publishing AccelStamped, 20 s per run, 2 cores shared by all three processes:

    per topic   single_threaded: lost / CPU    events: lost / CPU
    2 x 1 kHz   0 of 40002 / 36 %              0 of 40002 / 14 %
    2 x 2.5 kHz 16729 of 100002 / 30 %         0 of 100002 / 25 %
    2 x 4 kHz   53932 of 160002 / 33 %         0 of 160002 / 25 %

Both keep up with the required 2 x 1 kHz; the default executor drops silently from about
4 k msg/s on, EventsExecutor recorded 8 k msg/s without loss using less CPU: it is the default
(rclpy 7.1.6 runs it in a spin_once loop, see flexlink_common.ros_executor).
"""

import time
from collections.abc import Callable
from typing import Any

from flexlink_common.param_table import config_from
from flexlink_common.ros_executor import run_node, spin, take_pending
from flexlink_common.ros_logging import node_logger
from flexlink_common.ros_loss import LossWatch
from flexlink_common.ros_params import declare_table
from flexlink_common.validation import shown_name
from rclpy._rclpy_pybind11 import RCLError  # defined there only
from rclpy.clock import Clock, ClockChange, ClockType, JumpThreshold, ROSClock, TimeJump
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.subscription import Subscription
from rclpy.topic_endpoint_info import TopicEndpointInfo

from flexlink_tools import bag_types
from flexlink_tools.bag_check import RECOVER_HINT
from flexlink_tools.bag_writer import BagWriter
from flexlink_tools.errors import BagError, FlexlinkError, ToolConfigError
from flexlink_tools.log_clock import LogClock
from flexlink_tools.loss_tally import LossTally
from flexlink_tools.recorder_config import PARAMS, RecorderConfig
from flexlink_tools.ros_bag import message_class, offered_qos, subscription_qos

# Messages about the bag go through this logger, not the node's: at SIGINT the node's rosout
# publisher is gone before the bag is closed (its log calls would fail noisily).
BAG_LOGGER = 'recorder.bag'
DISCOVERY_POLL_S = 0.1  # how often the graph is checked for publishers of missing topics [s]


class Recorder(Node):
    """Subscribe to the configured topics as they appear and write every message to the bag."""

    def __init__(self, **kwargs: Any) -> None:
        """Build the node; ``kwargs`` are rclpy Node's (``namespace``, ``context``, ...)."""
        super().__init__('recorder', **kwargs)
        # an invalid value raises here: the node does not start
        self._config = config_from(RecorderConfig, declare_table(self, PARAMS))
        self._missing = [self._resolved(name) for name in self._config.topic_names]
        self._writer: BagWriter | None = BagWriter(self._config.output_dir,
                                                   flush_period_s=self._config.flush_period_s)
        self._pending: list[tuple[int, bytes]] = []  # received before the first clock reading
        self._lost = LossTally()
        self._loss = LossWatch(self)
        self.failed = False  # a write failed: the bag is left for bag-recover
        self._log_clock = LogClock()
        # The node clock's reading while it is on ROS time (/clock), None on system time; kept
        # by the jump callback, so that a message costs no rclpy clock read (see _log_time_ns).
        self._ros_time_ns: int | None = None
        self._on_clock_step()
        # Every /clock step and every switch to or from ROS time, at the moment the node's
        # clock takes it.
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=Duration(nanoseconds=1),
                          min_backward=Duration(nanoseconds=-1), on_clock_change=True),
            post_callback=self._on_clock_step)
        wall = Clock(clock_type=ClockType.STEADY_TIME)  # sim time may stall: flush on wall time
        self._wall = wall
        self._start_ns = wall.now().nanoseconds
        self._warned = False
        self.create_timer(self._config.flush_period_s / 2.0, self._flush, clock=wall)
        self._discovery = self.create_timer(DISCOVERY_POLL_S, self._discover, clock=wall)
        # every topic's subscription and its callback, for `_take_pending`
        self._takes: list[tuple[Subscription, Callable[[bytes], None]]] = []
        node_logger(self).info(f'recording {", ".join(self._missing)} to '
                               f'{self._writer.folder} ({self._config.executor} executor)')
        self._discover()

    def _resolved(self, name: str) -> str:
        """Return ``name`` resolved in the node's namespace (rcl's rules).

        Raises
        ------
        ToolConfigError
            Naming the topic, if rcl refuses the name.
        """
        try:
            return self.resolve_topic_name(name)
        except RCLError as err:  # rcl's reason, without its source location
            reason = str(err).split(', at ')[0]
            msg = f'topics: {shown_name(name)!r} is not a topic name ({reason})'
            raise ToolConfigError(msg) from None

    @property
    def executor_name(self) -> str:
        """The ``executor`` parameter: which executor main() spins the node with."""
        return self._config.executor

    # ------------------------------------------------------------------ discovery
    def _discover(self) -> None:
        for topic in list(self._missing):
            infos = self.get_publishers_info_by_topic(topic)
            if infos:
                self._missing.remove(topic)
                self._subscribe(topic, infos)
        if not self._missing:
            self._discovery.cancel()
        elif not self._warned and self._elapsed_s() > self._config.discovery_timeout_s:
            self._warned = True
            node_logger(self).warning(
                f'no publisher after {self._config.discovery_timeout_s} s for '
                f'{", ".join(self._missing)}; recording them once they appear')

    def _subscribe(self, topic: str, infos: list[TopicEndpointInfo]) -> None:
        msgtype = infos[0].topic_type
        if any(i.topic_type != msgtype for i in infos):
            node_logger(self).warning(f'{topic}: publishers disagree on the type; '
                                      f'recording {msgtype}')
        try:
            type_info = bag_types.type_info(msgtype)
            msg_class = message_class(msgtype)
        except (FlexlinkError, ImportError, AttributeError) as err:
            node_logger(self).error(f'{topic}: not recorded: {err}')
            return
        qos = subscription_qos([i.qos_profile for i in infos], self._config.queue_depth)
        if (writer := self._writer) is None:
            return
        try:
            channel = writer.add_topic(topic, type_info,
                                       [offered_qos(i.qos_profile) for i in infos])
        except BagError as err:
            self._fail(err)
            return

        def on_raw(data: bytes) -> None:
            self._on_raw(channel, data)

        def on_lost(total: int) -> None:
            self._lost.update(topic, total)

        subscription = self.create_subscription(msg_class, topic, on_raw, qos, raw=True)
        reported = self._loss.watch(subscription, on_lost)
        self._lost.add_topic(topic, reported=reported)
        if not reported:
            node_logger(self).warning(f'{topic}: this rmw does not report lost messages')
        self._takes.append((subscription, on_raw))
        node_logger(self).info(f'{topic}: {msgtype}, {qos.reliability.name.lower()}')

    def _elapsed_s(self) -> float:
        return (self._wall.now().nanoseconds - self._start_ns) / 1e9

    # ------------------------------------------------------------------ recording
    def _on_clock_step(self, jump: TimeJump | None = None) -> None:
        clock = self.get_clock()
        if not (isinstance(clock, ROSClock) and clock.ros_time_is_active):
            self._ros_time_ns = None
            return
        if jump is not None and jump.clock_change == ClockChange.ROS_TIME_ACTIVATED:
            self._log_clock = LogClock()  # a new time source: no steps of the old one
        self._ros_time_ns = clock.now().nanoseconds
        if self._ros_time_ns:  # 0: no /clock yet
            self._log_clock.step(self._ros_time_ns, time.monotonic_ns())

    def _log_time_ns(self) -> int:
        """Return the receive time [ns]: the node clock, between /clock steps as LogClock says."""
        ros_time_ns = self._ros_time_ns
        if ros_time_ns is None:
            return time.time_ns()  # the node clock on system time: CLOCK_REALTIME, as rcl's
        if ros_time_ns == 0:
            return 0  # no /clock yet
        return self._log_clock.stamp(ros_time_ns, time.monotonic_ns())

    def _on_raw(self, channel: int, data: bytes) -> None:
        # A single-argument callback: EventsExecutor (rclpy 7.1.6) fails on two-argument ones.
        writer = self._writer
        if writer is None:
            return  # failed: shutting down
        now_ns = self._log_time_ns()
        if now_ns == 0:  # use_sim_time before the first /clock: hold, keep the order
            self._pending.append((channel, data))
            return
        try:
            if self._pending:
                self._write_pending(writer, now_ns)
            writer.write(channel, now_ns, data)
        except BagError as err:
            self._fail(err)

    def _write_pending(self, writer: BagWriter, log_time_ns: int) -> None:
        for channel, data in self._pending:
            writer.write(channel, log_time_ns, data)
        get_logger(BAG_LOGGER).warning(f'{len(self._pending)} messages arrived before the '
                                       f'first /clock: logged at {log_time_ns} ns')
        self._pending.clear()

    def _take_pending(self) -> None:
        """Write everything waiting in the subscriptions' queues; the bag is closing.

        rclpy 7.1.6's EventsExecutor can leave the last messages of a stream in a queue with
        no event to come for them, and SIGINT can come before any executor took them: they
        would be lost with the process. They are taken here (``ros_executor.take_pending``),
        which still works after SIGINT shut the context down. Only here: a take ahead of the
        executor while the recorder runs would log its messages before the /clock updates
        that came between them (seen: link_state logged 1.6 s early on simulated time).
        """
        for subscription, on_raw in self._takes:
            take_pending(subscription, on_raw)

    def _flush(self) -> None:
        if self._writer is not None:
            try:
                self._writer.flush_if_due()
            except BagError as err:
                self._fail(err)

    def _fail(self, err: BagError, doing: str = 'recording stopped') -> None:
        """End the recorder on a failed write: one line, then shut down (main exits 1).

        Raising from the callback instead would make the executor log a traceback. The
        writer is dead: its bag stays as a killed recorder's, which bag-recover completes.
        """
        folder = self._config.output_dir
        self._writer = None
        self.failed = True
        get_logger(BAG_LOGGER).fatal(f'{err}; {doing}; {RECOVER_HINT} {folder} '
                                     f'{self._lost.summary()}')
        self.context.try_shutdown()

    def destroy_node(self) -> None:
        """Close the bag before the node goes (run_node calls this on every exit)."""
        self.close()
        self._loss.destroy()
        super().destroy_node()  # type: ignore[no-untyped-call]  # rclpy leaves it unannotated

    def record(self) -> int:
        """Spin until a stop is requested, then close the bag; return 1 if a write failed, else 0.

        The node's run in :func:`flexlink_common.ros_executor.run_node`: the bag is complete
        before the hand-over of what the node published (its parameter events and log, for up
        to ``HANDOVER_TIMEOUT_S``), so a kill during that loses nothing.
        """
        try:
            spin(self, self.executor_name)
        except ExternalShutdownException:
            if not self.failed:  # shut down from elsewhere; a failed write shuts down itself
                raise
        self.close()
        return 1 if self.failed else 0

    def close(self) -> None:
        """Close the bag (summary, metadata.yaml) and log what it holds."""
        if self._writer is None:
            return
        self._take_pending()  # what arrived but was not taken yet
        self._loss.poll()  # the totals up to now, for the summary
        writer = self._writer
        if writer is None:
            return  # a write of those failed
        writer.custom_data.update(self._lost.custom_data())
        try:
            if self._pending:
                self._write_pending(writer, 0)
            writer.close()
        except BagError as err:
            self._fail(err, 'the bag is not closed')
            return
        self._writer = None
        counts = ', '.join(f'{t.name} {t.message_count}' for t in writer.topics) or 'no topics'
        get_logger(BAG_LOGGER).info(f'closed {writer.folder}: {writer.message_count} messages '
                                    f'({counts}) {self._lost.summary()}')


def main(args: list[str] | None = None) -> None:
    """Run the recorder until SIGINT/SIGTERM, then close the bag, then hand over (run_node).

    Raises
    ------
    SystemExit
        With status 1 on bad parameters or a failed write (a full disk).
    """
    run_node(Recorder, 'recorder', args, run=Recorder.record)
