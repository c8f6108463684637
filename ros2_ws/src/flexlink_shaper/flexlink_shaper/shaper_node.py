"""shaper_node: input-shapes commands (cmd_accel_raw -> cmd_accel, or the other command types).

Commands are taken and published serialized (:mod:`flexlink_shaper.cdr_accel`: rclpy's
conversion to message objects cost more than the shaping), spun by the EventsExecutor (the
``executor`` parameter), with a look every ``DRAIN_PERIOD_S`` for inputs the executor left in
the queue; scripts/bench_shaper.py measures the node against a plain relay.

The message is ``command_type``'s (read-only): ``accel_stamped`` (geometry_msgs/AccelStamped,
cmd_accel_raw -> cmd_accel), ``twist_stamped`` (geometry_msgs/TwistStamped, cmd_vel_raw ->
cmd_vel), ``twist`` (geometry_msgs/Twist, cmd_vel_raw -> cmd_vel) or ``float64_multi_array``
(std_msgs/Float64MultiArray, commands_raw -> commands, forward_command_controller's input).
The unstamped ones are stamped on arrival with the node clock (the stamp the filter and the
tail run on; it does not go out). An array's length is fixed by the first accepted one: an
array of another length is dropped, counted, with the two lengths named; its layout goes out
as it came. An array message of more than ``config.MAX_ARRAY_BYTES`` is dropped unread.
Input shaping is linear and time-invariant, so a velocity command is shaped by the same filter
as an acceleration (the shaped velocity is the integral of the shaped acceleration).

The components ``shaped_channels`` names (every one by default) are shaped by the streaming
scatter-form filter of :mod:`flexlink_shaper.fixed_filter`; the others go out in the same messages,
at the same stamps, with the newest accepted input's values: every output is stamped at or after
the newest input, so that is the raw command held at the output stamp (at an input's answer, that
input itself). Each input is answered at once with the shaped value at its stamp (same header).
After the input stops or goes sparse, the shaped tail keeps coming at ``output_rate_hz``, stamped
on the input's time base (last input stamp plus the clock time elapsed since it arrived, or since
its stamp if the clock then read earlier: a node that lags its /clock never stamps the tail ahead
of time), until the output is constant. The tail starts once no input has arrived for
``max_interp_gap_s`` (the gap beyond which the filter treats the input as a staircase): before that
the next sample of a dense stream, or a backlog queued while the node was starved of CPU, may still
come, and tail samples computed without it would be stale. The samples the tail then owes go out at
once, so a sparse controller's staircase reaches the robot at most ``max_interp_gap_s`` late. Tail
samples are provisional: if an input arrives after tail samples stamped later than it (the node was
stalled longer than that), it is still answered at its own stamp and the tail restarts from it; a
consumer that queues commands by stamp, such as sim_node, lets a command supersede the queued ones
stamped at or after it.

Parameters (:data:`flexlink_shaper.config.PARAMS`) change live, with the semantics of the stock
tools (:class:`flexlink_common.ros_params.LiveParameters`): a ``ros2 param load`` request is
validated as a whole and committed once, an atomic request as a whole, a ``ros2 param set``
alone; a refusal names the parameter and the old shaper stays. A change is designed once,
when it is validated (the configuration carries its design). A new shaper goes in with the
filter's bumpless handover, at most once per ``CHANGE_SPACING_S`` and per duration of the
shapers of the last change (every handover keeps the old impulses in play for a shaper
duration, so a storm of changes would otherwise starve the command path): a change within
that time of the last one goes in when it has passed, and only the newest of such changes
does; ``shaper_status`` describes the shaper in force, the parameters the newest values.
During silence the handover, and the tail it makes, start at the node's current time, so no
command is ever stamped before the change. With ``schedule`` the shaper runs on the fork's
phase clock (:mod:`flexlink_shaper.scheduled_filter`), advanced by every output; commands
outside the schedule's table are warned about (throttled). With ``shaper_type`` ``custom`` the
shaper is the impulse sequence ``custom_amplitudes`` at ``custom_times_s``, as given; it
changes live as any other shaper does (a ``ros2 param load`` of the type and both arrays is
validated as a whole).

Bad input is never propagated: components that are not finite or beyond ``max_abs_command``,
duplicate or out-of-order stamps, and stamps further than ``stamp_tolerance_s`` from the node's
clock (another time base: wall time into a ``use_sim_time`` node, a controller's own epoch) are
dropped, counted and warned about (throttled). After ``time_base_reset_count`` commands in a
row stamped before the last accepted one (a controller restarted on an earlier time base) the
node continues on the new time base without a jump of the output. Output stamps stay within
``builtin_interfaces/Time``'s int32 seconds; an unset (zero) stamp is replaced by the arrival
time on the clock, with a warning. While the node's clock reads zero (``use_sim_time`` and no
/clock yet) nothing can be timed: commands are dropped with that reason and ``shaper_status``
says so; the status is published on the steady clock, so it keeps coming without /clock.
"""

import dataclasses
import time
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

from flexlink_common import ros_qos as qos
from flexlink_common.ros_executor import run_node, take_pending, take_pending_clock
from flexlink_common.ros_logging import node_logger
from flexlink_common.ros_loss import LossWatch
from flexlink_common.ros_params import LiveParameters, declare_table
from flexlink_msgs.msg import ShaperStatus
from geometry_msgs.msg import AccelStamped, Twist, TwistStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from rclpy.timer import Timer
from std_msgs.msg import Float64MultiArray

from flexlink_shaper import cdr_accel
from flexlink_shaper.config import (
    MAX_ARRAY_BYTES,
    MAX_ARRAY_LENGTH,
    PARAMS,
    VECTOR_CHANNELS,
    ShaperConfig,
    build_schedule,
    build_shaper,
    check_field,
    config_from_params,
    design_damping_ratios,
    design_frequencies_hz,
    design_text,
    import_design_libraries,
)
from flexlink_shaper.errors import FlexlinkError
from flexlink_shaper.shaping_stream import ShapingStream

_Parsed = TypeVar('_Parsed')
NS_PER_S = 1_000_000_000
N_CHANNELS = 6  # linear x, y, z and angular x, y, z of geometry_msgs/Accel and Twist
_COMPONENTS = VECTOR_CHANNELS
#: Per command_type: the message type and the shaped topic (the input is its name + '_raw')
TOPICS = {'accel_stamped': (AccelStamped, 'cmd_accel'),
          'twist_stamped': (TwistStamped, 'cmd_vel'),
          'twist': (Twist, 'cmd_vel'),
          'float64_multi_array': (Float64MultiArray, 'commands')}
WARN_THROTTLE_S = 2.0
WARN_THROTTLE_NS = round(WARN_THROTTLE_S * NS_PER_S)
#: Shortest spacing of the shaper changes put in force [s]; a change also waits until the
#: shapers of the last one have lasted their duration. Each change keeps the old shaper's
#: impulses (or, for a schedule switched, the old filter) in play for a shaper duration
#: (1.03 s for the default EI2 at 1.46 Hz), so an output costs more the more changes came
#: within that duration: 38 us per sample without changes, 155 us with one every 0.25 s,
#: 294 us with one every 0.1 s, 10 ms (ten periods of a 1 kHz stream) with one every 10 ms
#: (docs/design/shaper_performance.md). Waiting for the duration keeps about two in play.
CHANGE_SPACING_S = 0.25
#: Period of the look for inputs the executor left in the queue [s]: a stranded input is
#: answered at most this late (0.05 s: the default max_interp_gap_s, within which the tail
#: waits for late inputs anyway)
DRAIN_PERIOD_S = 0.05


class ShaperNode(Node):
    """Shape every command and keep publishing the shaped tail."""

    def __init__(self, **kwargs: Any) -> None:
        """Build the node; ``kwargs`` are rclpy Node's (``namespace``, ``context``, ...)."""
        super().__init__('shaper_node', **kwargs)
        import_design_libraries()  # not in the first live change's callback
        self._config = config_from_params(declare_table(self, PARAMS))  # invalid: no start
        self._shaping = self._config  # the configuration whose shaper is in force
        self._kind = self._config.command_type
        self._channels = self._config.channels  # shaped ones; None: every one
        self._held: tuple[float, ...] = ()  # the newest accepted input, every channel
        # an array's length comes with the first one; until then the filter has one channel
        self._length = None if self._kind == 'float64_multi_array' else N_CHANNELS
        self._prefix = b''  # the newest array's serialized layout, which goes out with it
        self._filter = self._new_filter(self._length or 1)
        self._accepted = self._rejected = self._far_stamped = self._clamped = 0
        self._earlier = 0  # consecutive commands stamped before the last accepted one
        self._lost = self._lost_before = 0  # lost by the middleware: now, and by old topics
        # Internal times are stream times: a message stamp plus this offset, which changes
        # only when the stream's time base jumps back (time_base_reset_count) [ns].
        self._offset_ns = 0
        self._last_rejection = ''
        self._warned_ns: dict[str, int] = {}  # monotonic time of each kind's last warning
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._now = self.get_clock().now  # the node's clock (use_sim_time swaps its source)
        # The filter runs on seconds since this origin: float64 seconds since 1970 resolve only
        # 0.2 us, since the node's start a nanosecond for years.
        self._origin_ns = self._now().nanoseconds // NS_PER_S * NS_PER_S
        self._frame_id = ''  # of the newest input: its bytes, and as they go out
        self._frame = b''
        self._frame_block = cdr_accel.string_block(b'')
        self._input_ns: int | None = None  # newest input, stream time [ns]
        self._input_clock_ns = 0  # clock time when it arrived
        self._output_ns = 0  # stream time of the last output: the tail continues after it
        self._change_due_ns = 0  # steady time from which the next change may go in [ns]
        self._limits()
        self._loss = LossWatch(self, period_s=None)  # polled by the periodic look
        self._status_pub = self.create_publisher(ShaperStatus, 'shaper_status',
                                                 qos.command_qos())
        self._pub, self._sub = self._make_topics()
        self._tail_timer, self._status_timer = self._make_timers()
        # runs only while a deferred change waits (`_commit`, `_on_change_due`)
        self._change_timer = self.create_timer(CHANGE_SPACING_S / 5.0, self._on_change_due,
                                               clock=self._steady, autostart=False)
        self._stranded = 0  # inputs _take_stranded found in the queue before the executor
        self._drain_timer = self.create_timer(DRAIN_PERIOD_S, self._take_stranded,
                                              clock=self._steady)
        self._params = LiveParameters(self, PARAMS, self._config, _changed, check_field,
                                      self._commit, on_refusal=self._note_refusal)
        self._publish_status()

    def _new_filter(self, length: int) -> ShapingStream:
        """Build a filter of the shaper in force for the shaped ones of ``length`` channels."""
        n = length if self._channels is None else len(self._channels)
        return ShapingStream(build_shaper(self._shaping), n,
                             schedule=build_schedule(self._shaping),
                             max_interp_gap_s=self._config.max_interp_gap_s,
                             velocity_trim=self._config.schedule_velocity_trim)

    def _limits(self) -> None:
        """Hoist what every command checks out of the callback: tolerance [ns] and bound."""
        self._tolerance_ns = round(self._config.stamp_tolerance_s * NS_PER_S)
        self._max_abs = self._config.max_abs_command

    def destroy_node(self) -> None:
        """Destroy the lost-message watch's events, then the node (run_node calls this)."""
        self._loss.destroy()
        super().destroy_node()  # type: ignore[no-untyped-call]  # rclpy leaves it unannotated

    @property
    def executor_name(self) -> str:
        """The ``executor`` parameter: which executor main() spins the node with."""
        return self._config.executor

    def _reopen_topics(self) -> None:
        """Re-create the command topics (a new ``qos_depth``); the losses so far are kept."""
        self.destroy_publisher(self._pub)
        self._loss.unwatch(self._sub)
        self.destroy_subscription(self._sub)
        self._lost_before = self._lost
        self._pub, self._sub = self._make_topics()

    def _make_topics(self) -> tuple[Publisher, Subscription]:
        """Create the shaped output's publisher and the raw input's subscription."""
        profile = qos.command_qos(self._config.qos_depth)
        # the depth is qos_depth's (live); a re-created topic reads the same overrides again
        msg_type, topic = TOPICS[self._kind]
        self._callback = {'twist': self._on_twist,
                          'float64_multi_array': self._on_array}.get(self._kind, self._on_command)
        pub = self.create_publisher(msg_type, topic, profile,
                                    qos_overriding_options=qos.overridable(depth=False))
        sub = self.create_subscription(
            msg_type, topic + '_raw', self._callback, profile, raw=True,
            qos_overriding_options=qos.overridable(depth=False))
        self._loss.watch(sub, self._on_lost)
        return pub, sub

    def _make_timers(self) -> tuple[Timer, Timer]:
        """Create the tail's timer (``output_rate_hz``) and the status timer (steady clock)."""
        self._tail_period_ns = round(NS_PER_S / self._config.output_rate_hz)
        # the tail's timer is cancelled, nothing owed (`_on_tail`): the timer's is_canceled()
        # kept as a flag, since every input asks and that is a call into rcl
        self._tail_idle = False
        return (self.create_timer(1.0 / self._config.output_rate_hz, self._on_tail),
                self.create_timer(1.0 / self._config.status_rate_hz, self._publish_status,
                                  clock=self._steady))

    def _restart_timers(self) -> None:
        """Re-create both timers at the current rates."""
        self.destroy_timer(self._tail_timer)
        self.destroy_timer(self._status_timer)
        self._tail_timer, self._status_timer = self._make_timers()

    # ------------------------------------------------------------------ commands
    def _on_command(self, data: bytes) -> None:
        # Every input runs this, up to thousands per second: it reads the serialized message
        # (rclpy's conversion into a message object cost more than the shaping), attribute
        # look-ups are hoisted (_limits) and the checks inlined.
        now_ns = self._now().nanoseconds
        fields = cdr_accel.parse(data)
        if fields is None:
            self._reject(f'dropped command: {len(data)} bytes that are not a serialized '
                         f'{TOPICS[self._kind][0].__name__}')
            return
        sec, nanosec, frame, sample = fields
        stamp_ns = sec * NS_PER_S + nanosec
        if now_ns == 0 or stamp_ns == 0 or stamp_ns > cdr_accel.MAX_STAMP_NS or (
                self._tolerance_ns and abs(stamp_ns - now_ns) > self._tolerance_ns):
            odd_ns = self._odd_stamp(stamp_ns, now_ns)
            if odd_ns is None:
                return
            stamp_ns = odd_ns
        limit = self._max_abs
        if not (abs(sample[0]) <= limit and abs(sample[1]) <= limit  # NaN fails too
                and abs(sample[2]) <= limit and abs(sample[3]) <= limit
                and abs(sample[4]) <= limit and abs(sample[5]) <= limit):
            self._reject_value(sample)
            return
        self._take(stamp_ns, now_ns, sample)
        if frame != self._frame:
            self._frame, self._frame_id = frame, frame.decode('utf-8', 'replace')
            self._frame_block = cdr_accel.string_block(frame)

    def _arrived(self, data: bytes, parse: Callable[[bytes], _Parsed | None],
                 type_name: str) -> tuple[int, _Parsed] | None:
        """Parse an unstamped command; return its arrival time [ns] and content, or None.

        None when the bytes are not a serialized ``type_name`` or the clock reads zero (then
        nothing can be timed): the command is dropped and counted.
        """
        now_ns = self._now().nanoseconds
        parsed = parse(data)
        if parsed is None:
            self._reject(f'dropped command: {len(data)} bytes that are not a serialized '
                         f'{type_name}')
            return None
        if now_ns == 0:
            self._odd_stamp(now_ns, now_ns)  # rejects: nothing can be timed
            return None
        return now_ns, parsed

    def _on_twist(self, data: bytes) -> None:
        """Take an unstamped geometry_msgs/Twist: stamped with the node clock on arrival."""
        arrived = self._arrived(data, cdr_accel.parse_twist, 'geometry_msgs/Twist')
        if arrived is None:
            return
        now_ns, sample = arrived
        if not all(map(self._max_abs.__ge__, map(abs, sample))):  # NaN fails too
            self._reject_value(sample)
            return
        self._take(now_ns, now_ns, sample)

    def _on_array(self, data: bytes) -> None:
        """Take a std_msgs/Float64MultiArray: stamped on arrival, its length the first's."""
        if len(data) > MAX_ARRAY_BYTES:  # not read: its values alone would cost more
            self._reject(f'dropped command: {len(data)} bytes, more than the {MAX_ARRAY_BYTES} '
                         f'a Float64MultiArray of at most {MAX_ARRAY_LENGTH} entries may have')
            return
        arrived = self._arrived(data, cdr_accel.parse_array, 'std_msgs/Float64MultiArray')
        if arrived is None:
            return
        now_ns, (prefix, sample) = arrived
        if self._length is None:
            if not self._fix_length(len(sample)):
                return
        elif len(sample) != self._length:
            self._reject(f"dropped command: data has {len(sample)} entries, the stream's first "
                         f'array fixed {self._length}')
            return
        if not all(map(self._max_abs.__ge__, map(abs, sample))):
            self._reject_value(sample)
            return
        self._prefix = prefix
        self._take(now_ns, now_ns, sample)

    def _fix_length(self, length: int) -> bool:
        """Fix the arrays' length at the first one's and build the filter; False: refused."""
        channels = self._channels or ()
        if length == 0:
            what = 'no channel to shape'
        elif length > MAX_ARRAY_LENGTH:
            what = f'more than the {MAX_ARRAY_LENGTH} the node shapes'
        elif channels and channels[-1] >= length:
            what = f'shaped_channels names index {channels[-1]}'
        else:
            self._length = length
            self._filter = self._new_filter(length)
            return True
        self._reject(f'dropped command: data has {length} entries, {what}')
        return False

    def _reject_value(self, sample: tuple[float, ...]) -> None:
        limit = self._max_abs
        bad = next(i for i, v in enumerate(sample) if not abs(v) <= limit)
        name = f'data[{bad}]' if self._kind == 'float64_multi_array' else _COMPONENTS[bad]
        self._reject(f'dropped command: {name} = {sample[bad]!r} is not finite '
                     f'or beyond max_abs_command = {limit!r}')

    def _take(self, stamp_ns: int, now_ns: int, sample: tuple[float, ...]) -> None:
        """Shape a checked command stamped ``stamp_ns`` and answer it."""
        stream_ns = stamp_ns + self._offset_ns
        if self._input_ns is not None and stream_ns < self._input_ns:
            if not self._time_base(stamp_ns, now_ns):
                return
            stream_ns = stamp_ns + self._offset_ns  # on the new time base
        channels = self._channels
        try:
            self._filter.push((stream_ns - self._origin_ns) / NS_PER_S,
                              sample if channels is None else [sample[i] for i in channels])
        except FlexlinkError as err:
            self._reject(f'dropped command: {err}')
            return
        self._accepted += 1
        self._earlier = 0
        self._held = sample
        self._input_ns = stream_ns
        if self._tail_idle:
            self._wake_tail()
        # When it arrived, on the clock: not before its stamp, where stamps are held to the
        # clock. A starved node can take a backlog of inputs before the /clock messages that
        # came with them (take_pending takes every queued input at once), reading a clock that
        # lags their stamps; the silence, and the tail's stamps, counted from that clock would
        # run ahead of time by the lag (the node's delay times the real-time factor).
        self._input_clock_ns = max(now_ns, stamp_ns) if self._tolerance_ns else now_ns
        self._publish(stream_ns)

    def _odd_stamp(self, stamp_ns: int, now_ns: int) -> int | None:
        """Return the stamp to shape a command at whose stamp or clock is odd; None: dropped.

        A clock at zero (no /clock yet) times nothing; an unset stamp is the arrival time;
        a stamp beyond ``stamp_tolerance_s`` from the clock is on another time base; one
        after `cdr_accel.MAX_STAMP_NS` (a nanosec field of 1 s or more in the last second an
        int32 sec holds) could not stamp the output.
        """
        if now_ns == 0:
            self._reject('dropped command: the node clock reads 0 (use_sim_time is true and no '
                         '/clock has arrived), so no command can be timed: start the /clock '
                         'publisher, or run the node with use_sim_time:=false')
            return None
        if stamp_ns == 0:
            stamp_ns = now_ns
            self._warn('zero stamp',
                       'command with an unset (zero) stamp: using its arrival time; stamp '
                       'commands with the clock of the node that computes them (header.stamp = '
                       'get_clock().now()) so that they are shaped at the time they are meant '
                       'for')
        if stamp_ns > cdr_accel.MAX_STAMP_NS:
            sec, nanosec = divmod(cdr_accel.MAX_STAMP_NS, NS_PER_S)
            self._reject(f'dropped command: stamp {stamp_ns / NS_PER_S:.3f} s is later than any '
                         f'header stamp can be ({sec}.{nanosec:09d} s): its nanosec field is '
                         '1 s or more')
            return None
        if self._tolerance_ns and abs(stamp_ns - now_ns) > self._tolerance_ns:
            self._far_stamped += 1
            self._reject(f'dropped command: stamp {stamp_ns / NS_PER_S:.6f} s is '
                         f'{(stamp_ns - now_ns) / NS_PER_S:+.3f} s from the node clock '
                         f'{now_ns / NS_PER_S:.6f} s, beyond stamp_tolerance_s = '
                         f'{self._config.stamp_tolerance_s} s: is it on another time base '
                         '(wall time vs. use_sim_time)?')
            return None
        return stamp_ns

    def _take_stranded(self) -> None:
        """Answer the inputs the executor left in the queue (`ros_executor.take_pending`).

        The /clock messages waiting first (`ros_executor.take_pending_clock`): the inputs are
        timed on the newest clock. Then the lost-input total (`ros_loss.LossWatch.poll`).
        """
        self._loss.poll()
        take_pending_clock(self)
        taken = take_pending(self._sub, self._callback)
        if taken:
            self._stranded += taken
            self._warn('stranded', f'{self._stranded} inputs taken from the queue by the '
                       'periodic look, before the executor did (it may have left them there)')

    def _on_lost(self, total: int) -> None:
        self._lost = self._lost_before + total
        self._warn('lost', f'{self._lost} input commands lost before the node could read them '
                   '(reported by the middleware)')

    def _time_base(self, stamp_ns: int, now_ns: int) -> bool:
        """Count a command stamped before the last one; True once it starts a new time base.

        After ``time_base_reset_count`` of them in a row, the stream continues on the new time
        base: its stamps are mapped to stream time right after the last input (by the clock
        time since it arrived), so the filter, and the output, go on without a jump.
        """
        assert self._input_ns is not None
        self._earlier += 1
        count = self._config.time_base_reset_count
        last_ns = self._input_ns - self._offset_ns
        if count == 0 or self._earlier < count:
            self._reject(f'dropped command: stamp {stamp_ns / NS_PER_S:.6f} s is before the '
                         f'last accepted one, {last_ns / NS_PER_S:.6f} s ({self._earlier} in a '
                         f'row; {count} start a new time base)' if count else
                         f'dropped command: stamp {stamp_ns / NS_PER_S:.6f} s is before the last '
                         f'accepted one, {last_ns / NS_PER_S:.6f} s')
            return False
        mapped_ns = max(self._input_ns + max(now_ns - self._input_clock_ns, 1),
                        self._output_ns + 1)
        self._offset_ns = mapped_ns - stamp_ns
        node_logger(self).warning(
            f"the commands' time base jumped back by {(last_ns - stamp_ns) / NS_PER_S:.6f} s "
            f'({self._earlier} commands in a row before the last accepted one; the first '
            f'{self._earlier - 1} were dropped): continuing on the new time base (a controller '
            'restart?)')
        return True

    def _seconds(self, stream_ns: int) -> float:
        """Return a stream time as the filter's: seconds since the node's origin [s]."""
        return (stream_ns - self._origin_ns) / NS_PER_S

    def _silent_now_ns(self) -> int | None:
        """Return the current stream time while the input is silent, else None.

        Silent: no input for ``max_interp_gap_s``, so that the tail, not the next input, comes
        next. The time is the last input stamp plus the clock time elapsed since it arrived.
        """
        if self._input_ns is None:
            return None
        silent_ns = self._now().nanoseconds - self._input_clock_ns
        if silent_ns < self._config.max_interp_gap_s * NS_PER_S:
            return None
        return self._input_ns + silent_ns

    def _on_tail(self) -> None:
        """Publish the tail samples owed; time the next call by what can be owed next.

        Every call costs a wake-up of the process, which costs more CPU than shaping a
        command (docs/design/shaper_performance.md), so the timer does not run at
        ``output_rate_hz`` when nothing can be owed: while the input streams, it next fires
        when the input would fall silent (``max_interp_gap_s`` after the newest one); once
        the tail is out and the output constant, or before any input, it is cancelled until
        an input or a shaper change wakes it (`_wake_tail`). The samples owed and their
        stamps do not depend on when the timer fires.
        """
        now_ns = self._silent_now_ns()
        period_ns = self._tail_period_ns
        if now_ns is None:
            if self._input_ns is None:
                self._sleep_tail()
            else:  # streaming: nothing is owed before the input falls silent
                self._time_tail(self._input_clock_ns
                                + round(self._config.max_interp_gap_s * NS_PER_S)
                                - self._now().nanoseconds)
            return
        end_ns = self._tail_end_ns(period_ns)
        next_ns = self._output_ns + period_ns
        while next_ns <= now_ns and next_ns <= end_ns:
            self._publish(next_ns)
            next_ns += period_ns
        # the end again: an output may have started a settle trim, which ends later
        if next_ns > self._tail_end_ns(period_ns):  # the last output was the tail's end
            self._sleep_tail()
        else:
            self._time_tail(period_ns)

    def _tail_end_ns(self, period_ns: int) -> float:
        """Return the stream time of the tail's last sample [ns] (one period past its end)."""
        return min(self._origin_ns + self._filter.tail_end_s * NS_PER_S + period_ns,
                   cdr_accel.MAX_STAMP_NS + self._offset_ns)

    def _time_tail(self, wait_ns: int) -> None:
        """Have the tail's timer fire next in `wait_ns` [ns], at least a tail period."""
        period_ns = max(self._tail_period_ns, wait_ns)
        if self._tail_timer.timer_period_ns != period_ns:
            self._tail_timer.timer_period_ns = period_ns
            self._tail_timer.reset()  # a new period counts from now

    def _sleep_tail(self) -> None:
        """Cancel the tail's timer: nothing is owed until an input or a change."""
        self._tail_timer.cancel()
        self._tail_idle = True

    def _wake_tail(self) -> None:
        """Run the tail's timer at ``output_rate_hz`` from now (an input, a change)."""
        self._tail_idle = False
        self._tail_timer.timer_period_ns = self._tail_period_ns
        self._tail_timer.reset()

    def _publish(self, stream_ns: int) -> None:
        # on a schedule this advances the phase clock
        y = self._filter.output((stream_ns - self._origin_ns) / NS_PER_S)
        if self._filter.n_clamped > self._clamped:
            self._clamped = self._filter.n_clamped
            self._warn('clamped', f'command outside the frequency schedule ({self._clamped} so '
                       'far): its frequencies are held at the table ends')
        values = y.tolist()
        if self._channels is not None:
            values, shaped = list(self._held), values
            for i, v in zip(self._channels, shaped, strict=True):
                values[i] = v
        # serialized here: rclpy's conversion of a message object cost twice this
        if self._kind == 'twist':
            data = cdr_accel.serialize_twist(values)
        elif self._kind == 'float64_multi_array':
            data = cdr_accel.serialize_array(self._prefix, values)
        else:
            sec, nanosec = divmod(stream_ns - self._offset_ns, NS_PER_S)
            data = cdr_accel.serialize(sec, nanosec, self._frame_block, values)
        self._pub.publish(data)
        self._output_ns = stream_ns

    def _reject(self, reason: str) -> None:
        self._rejected += 1
        self._last_rejection = reason
        self._warn('rejected', f'{reason} ({self._rejected} dropped so far)')

    def _warn(self, topic: str, text: str) -> None:
        """Log a warning about ``topic`` at most once per ``WARN_THROTTLE_S``.

        Throttled here: rclpy's own ``throttle_duration_sec`` inspects the caller's frame on
        every call, 2.7 ms each on the loaded 2-core machine, more than shaping a command,
        so a node behind a backlog of bad or stale commands could never catch up.
        """
        now_ns = time.monotonic_ns()
        if now_ns - self._warned_ns.get(topic, -WARN_THROTTLE_NS) >= WARN_THROTTLE_NS:
            self._warned_ns[topic] = now_ns
            node_logger(self).warning(text)

    # ------------------------------------------------------------------ parameters
    def _note_refusal(self, reason: str) -> None:
        self._last_rejection = reason
        self._publish_status()

    def _commit(self, old: ShaperConfig, new: ShaperConfig) -> None:
        """Put a validated configuration in force (the post-set step of `LiveParameters`).

        Limits, topics and timers change at once; a new shaper or schedule too, unless the
        last one went in less than ``CHANGE_SPACING_S`` or its shapers' duration ago: then the
        newest configuration goes in when that has passed (`_on_change_due`), the ones between
        never.
        """
        self._config = new
        self._limits()
        self._filter.max_interp_gap_s = new.max_interp_gap_s
        self._filter.velocity_trim = new.schedule_velocity_trim
        if old.qos_depth != new.qos_depth:
            self._reopen_topics()
        if (old.output_rate_hz, old.status_rate_hz) != (new.output_rate_hz, new.status_rate_hz):
            self._restart_timers()
        if _same_shaper(new, self._shaping):
            self._shaping = new
            self._change_timer.cancel()  # a deferred change was undone
        elif self._steady.now().nanoseconds >= self._change_due_ns:
            self._change_shaper(new)
            self._change_timer.cancel()
        elif self._change_timer.is_canceled():
            self._change_timer.reset()  # deferred: `_on_change_due` puts it in
        self._wake_tail()  # the gap, the rate or the shaper may have changed what is owed
        self._publish_status()

    def _on_change_due(self) -> None:
        """Put in the shaper of the newest configuration once the spacing has passed."""
        if _same_shaper(self._config, self._shaping):
            self._change_timer.cancel()
        elif self._steady.now().nanoseconds >= self._change_due_ns:
            self._change_shaper(self._config)
            self._change_timer.cancel()
            self._wake_tail()  # the handover's tail
            self._publish_status()

    def _change_shaper(self, new: ShaperConfig) -> None:
        """Hand the filter over to the shaper and schedule of ``new`` (designed already)."""
        now_s = max(self._filter.last_stamp_s, self._seconds(self._output_ns))
        silent_ns = self._silent_now_ns()
        if silent_ns is not None and silent_ns > self._output_ns:
            # the input is silent: the handover and its tail start now, not at the last output
            # (which may be seconds old), so no command goes out stamped before the change
            now_s = max(now_s, self._seconds(silent_ns))
            self._output_ns = silent_ns
        old_s = self._filter.shaper.duration_s
        self._filter.change(build_shaper(new), build_schedule(new), now_s)
        self._shaping = new
        hold_s = max(CHANGE_SPACING_S, old_s, self._filter.shaper.duration_s)
        self._change_due_ns = self._steady.now().nanoseconds + round(hold_s * NS_PER_S)
        node_logger(self).info(f'shaper now {design_text(new)}'
                               f"{' on the schedule' if self._filter.scheduled else ''}, "
                               f'{self._filter.shaper.duration_s:.3f} s long')

    def _publish_status(self) -> None:
        shaper, c = self._filter.shaper, self._shaping  # the one in force, with its design
        status = ShaperStatus(
            shaper_type=c.shaper_type, enabled=c.enabled,
            design_frequencies=list(design_frequencies_hz(c)),
            damping_ratios=list(design_damping_ratios(c)),
            vibration_tolerance=c.vibration_tolerance,
            amplitudes=shaper.amplitudes.tolist(), times=shaper.times_s.tolist(),
            duration=shaper.duration_s, accepted_inputs=self._accepted,
            rejected_inputs=self._rejected, rejected_parameter_changes=self._params.refused,
            last_rejection=self._last_rejection, far_stamped_inputs=self._far_stamped,
            clock_waiting=self.get_clock().now().nanoseconds == 0, lost_inputs=self._lost,
            scheduled=self._filter.scheduled,
            scheduled_frequencies=self._filter.frequencies_now_hz.tolist(),
            clamped_commands=self._clamped, velocity_trims=self._filter.n_trims)
        status.header.stamp = self.get_clock().now().to_msg()
        status.header.frame_id = self._frame_id
        self._status_pub.publish(status)


def _same_shaper(a: ShaperConfig, b: ShaperConfig) -> bool:
    """Tell whether ``a`` and ``b`` shape with the same shaper and schedule (designs cached)."""
    return build_shaper(a) is build_shaper(b) and build_schedule(a) is build_schedule(b)


def _changed(config: ShaperConfig, changes: Mapping[str, Any]) -> ShaperConfig:
    """Return a validated configuration with ``changes`` applied (raises ShaperConfigError)."""
    return dataclasses.replace(config, **changes)


def main(args: list[str] | None = None) -> None:
    """Run shaper_node (the console script); ``args`` are rclpy's, e.g. ``--ros-args``."""
    run_node(ShaperNode, 'shaper_node', args)
