"""sim_node: the flexible fork under stamped base commands (cmd_accel, base_force -> link_state).

The axial command comes as ``command_type`` says (read-only):

- ``accel_stamped``: geometry_msgs/AccelStamped on cmd_accel, ``accel.linear.x`` [m/s²];
- ``twist_stamped``: geometry_msgs/TwistStamped on cmd_vel, ``twist.linear.x`` [m/s]
  differentiated: for consecutive velocities v_{k-1} at t_{k-1} and v_k at t_k, the
  acceleration (v_k - v_{k-1}) / (t_k - t_{k-1}) holds over [t_{k-1}, t_k) and zero from t_k
  until the next one, so the base reaches every commanded velocity at its stamp and holds the
  last one. The command for an interval is known only at its end: ``input_delay_s`` must
  exceed the velocity period (plus the delivery latency), or the interval applies late
  (counted). The first velocity starts the stream (the base starts at rest). A velocity
  stamped at or before the previous one supersedes, as any command does (an input shaper's
  provisional tail, corrected by a late input): the interval from the newest velocity stamped
  before it is derived again and the queued commands from there on are replaced; with no
  earlier velocity to differentiate against it is dropped;
- ``joint_trajectory``: trajectory_msgs/JointTrajectory on joint_trajectory, the
  accelerations of joint ``axis_joint``: each point's from the header stamp plus its
  ``time_from_start``, held to the next point (the trajectory's points must be closer than
  ``command_timeout_s``; trajectory_shaper_node samples every 10 ms). A zero header stamp is
  the arrival time, as for joint_trajectory_controller. A trajectory supersedes the queued
  commands from its first point on; it is refused whole if a point lacks the joint's
  acceleration or one is not finite, too large or unstable, and only its header stamp is held
  to ``stamp_tolerance_s`` (its points may run for longer). It is taken serialized: one of
  more than ``flexlink_common.cdr.MAX_TRAJECTORY_POINTS`` points, or bytes that are not a
  JointTrajectory, is dropped before rclpy builds it (rclpy builds every point as an object).

base_force (geometry_msgs/WrenchStamped, ``force.x``) is taken with every type.

Parameters come from :data:`flexlink_sim.config.PARAMS` and change live with the stock tools'
semantics (:class:`flexlink_common.ros_params.LiveParameters`: a ``ros2 param load`` request is
validated as a whole). Physical parameters are live: a change rebuilds the beam model once and
keeps the current modal state (same modes, so the coordinates keep their meaning); it is
refused, with the reason, if the command in force or any queued one would be at or beyond the
new critical acceleration. ``num_modes`` and ``publish_rate_hz`` are read-only. With
``publish_clock`` the node is the time source: it publishes /clock and runs
``real_time_factor`` times faster than the wall clock; otherwise it follows its own clock (wall
time, or /clock with ``use_sim_time``). The physics runs ``input_delay_s`` behind that clock
(see :mod:`flexlink_sim.command_queue`).

Nothing a topic or a parameter sends stops the node: a command that is not finite, absurd,
unstable, or stamped further than ``stamp_tolerance_s`` from the clock (wall time into a node
that publishes /clock, say) is dropped, counted and warned about (throttled), with both times
for a stamp; a command that turns out unstable when it applies is dropped the same way and the
base acceleration is zero instead.
"""

import dataclasses
import math
import time
from collections import deque
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from flexlink_common import ros_qos as qos
from flexlink_common.ros_executor import run_node, take_pending
from flexlink_common.ros_logging import node_logger
from flexlink_common.ros_loss import LossWatch
from flexlink_common.ros_params import LiveParameters, declare_table
from flexlink_common.ros_trajectory import serialized_callback
from flexlink_msgs.msg import LinkState
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

from flexlink_sim.beam import BeamModel
from flexlink_sim.command_queue import BaseCommand, CommandQueue
from flexlink_sim.config import (
    PARAMS,
    SimConfig,
    beam_model_from_config,
    check_field,
    config_from_params,
)
from flexlink_sim.errors import BeamConfigError, FlexlinkError
from flexlink_sim.sim_clock import SimClock

NS_PER_S = 1_000_000_000
WARN_THROTTLE_S = 2.0
SIM_START_TIME_NS = NS_PER_S  # ROS reads time 0 as "unset", so simulated time starts at 1 s
WALL_TICK_S = 0.002  # wall period of the stepping loop when the node is the time source [s]
# Batches at least this long go through BeamModel.simulate, shorter ones step by step: the
# batch path's fixed cost is that of a few dozen steps (docs/design/simulation.md).
BATCH_MIN_STEPS = 32
FREQUENCY_CACHE_SIZE = 4096  # accelerations whose natural frequencies are kept [-]
#: Velocities kept for a late one to supersede from: 4 s of a 1 kHz stream [-].
VELOCITY_HISTORY = 4096
#: Wall period of the look for commands the executor left in the queue [s]: in lockstep a
#: stranded last command holds the physics until it is taken (0.05 s, as shaper_node's).
DRAIN_PERIOD_S = 0.05
#: The wall clock the stepping reads [ns]: the steady clock of the node's wall timers (rcl's
#: steady time is CLOCK_MONOTONIC), read without building an rclpy Time each time.
_steady_ns = time.monotonic_ns


class SimNode(Node):
    """Integrate the beam core at ``publish_rate_hz`` and publish every state.

    main() spins it with rclpy's EventsExecutor (`flexlink_common.ros_executor`): its wall
    tick and every command wake it up, and the default executor rebuilds its wait set in
    Python at each wakeup. That executor can leave a command in a reliable queue with no
    event to come; a look every `DRAIN_PERIOD_S` of wall time takes it.
    """

    executor_name = 'events'

    def __init__(self, **kwargs: Any) -> None:
        """Build the node; ``kwargs`` are rclpy Node's (``namespace``, ``context``, ...)."""
        super().__init__('sim_node', **kwargs)
        self._config = config_from_params(declare_table(self, PARAMS))  # invalid: no start
        self._model = beam_model_from_config(self._config)
        self._mass_kg = self._model.total_moving_mass_kg  # of self._model, looked up per command
        self._built: tuple[SimConfig, BeamModel] | None = None  # the newest validated change
        self._state = self._model.static_state(0.0)
        self._queue = CommandQueue(self._config.command_timeout_s)
        self._dt_ns = round(NS_PER_S / self._config.publish_rate_hz)
        self._late_seen = 0
        self._dropped = 0
        self._accel_mps2 = 0.0  # command of the last step [m/s^2]
        self._timed_out = False
        self._frequencies_hz: dict[float, list[float]] = {}  # of self._model, by accel
        self._msg = LinkState(check_fields=False, header=Header(
            check_fields=False, frame_id='fork_base', stamp=TimeMsg(check_fields=False)))
        self._link_pub = self.create_publisher(LinkState, 'link_state', qos.STATE_QOS,
                                               qos_overriding_options=qos.overridable())
        depth = qos.command_qos()
        # a trajectory is taken serialized: its point count is checked before rclpy builds it
        msg_type, topic, callback, raw = {
            'accel_stamped': (AccelStamped, 'cmd_accel', self._on_accel, False),
            'twist_stamped': (TwistStamped, 'cmd_vel', self._on_velocity, False),
            'joint_trajectory': (JointTrajectory, 'joint_trajectory',
                                 serialized_callback(self._on_trajectory, self._drop), True),
        }[self._config.command_type]
        # the accepted (stamp [ns], velocity [m/s]), ascending: a late velocity supersedes from
        # the newest one before it (module docstring)
        self._velocities: deque[tuple[int, float]] = deque(maxlen=VELOCITY_HISTORY)
        self._lost = {topic: 0, 'base_force': 0}  # reported by the middleware
        self._subs = [
            (self.create_subscription(msg_type, topic, callback, depth,
                                      qos_overriding_options=qos.overridable(), raw=raw),
             callback),
            (self.create_subscription(WrenchStamped, 'base_force', self._on_force, depth,
                                      qos_overriding_options=qos.overridable()),
             self._on_force)]
        self._loss = LossWatch(self, period_s=None)  # polled by the periodic look
        self._loss.watch(self._subs[0][0], lambda n: self._on_lost(topic, n))
        self._loss.watch(self._subs[1][0], lambda n: self._on_lost('base_force', n))
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(DRAIN_PERIOD_S, self._take_stranded, clock=self._wall)
        config = self._config
        self._sim_clock = SimClock(
            self._dt_ns, round(NS_PER_S / config.clock_rate_hz), self._delay_ns(config),
            SIM_START_TIME_NS if config.publish_clock else self.get_clock().now().nanoseconds,
            _steady_ns(), time_source=config.publish_clock,
            lockstep=config.lockstep, lockstep_timeout_ns=self._timeout_ns(config),
            real_time_factor=config.real_time_factor)
        if config.publish_clock:
            self._clock_pub = self.create_publisher(ClockMsg, '/clock', qos.CLOCK_QOS)
            self._clock_msg = ClockMsg(check_fields=False, clock=TimeMsg(check_fields=False))
            self.create_timer(WALL_TICK_S, self._tick, clock=self._wall)
        else:
            self.create_timer(self._dt_ns / NS_PER_S, self._tick)
        self._params = LiveParameters(self, PARAMS, self._config, self._changed, check_field,
                                      self._commit)

    @staticmethod
    def _delay_ns(config: SimConfig) -> int:
        return round(config.input_delay_s * NS_PER_S)

    @staticmethod
    def _timeout_ns(config: SimConfig) -> int:
        return round(config.lockstep_timeout_s * NS_PER_S)

    # ------------------------------------------------------------------ commands
    def _on_accel(self, msg: AccelStamped) -> None:
        accel = msg.accel.linear.x
        self._push(msg.header.stamp, accel, accel * self._mass_kg)

    def _on_velocity(self, msg: TwistStamped) -> None:
        """Differentiate linear.x against the previous velocity (module docstring)."""
        velocity = msg.twist.linear.x
        stamp_ns = self._stamp_ns(msg.header.stamp)
        if not math.isfinite(velocity):
            self._drop(f'twist.linear.x = {velocity!r} m/s is not finite')
            return
        earlier = self._velocities
        if earlier and stamp_ns <= earlier[-1][0]:  # supersedes: from the newest one before it
            earlier = deque(v for v in earlier if v[0] < stamp_ns)
            if not earlier:
                self._drop(f'velocity stamp {stamp_ns / NS_PER_S:.6f} s is not after the '
                           f'previous one, {self._velocities[-1][0] / NS_PER_S:.6f} s, and no '
                           'earlier velocity is known to differentiate against')
                return
        if not earlier:
            commands = [(stamp_ns, 0.0)]
        else:
            last_ns, last_mps = earlier[-1]
            accel = (velocity - last_mps) / ((stamp_ns - last_ns) / NS_PER_S)
            commands = [(last_ns, accel), (stamp_ns, 0.0)]
        if self._push_all(commands, stamp_ns):
            if earlier is not self._velocities:
                self._velocities = deque(earlier, maxlen=VELOCITY_HISTORY)
            self._velocities.append((stamp_ns, velocity))

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        """Queue the axis joint's point accelerations (module docstring)."""
        joint = self._config.axis_joint
        if joint not in msg.joint_names:
            self._drop(f'joint_names {list(msg.joint_names)} lacks axis_joint {joint!r}')
            return
        j = list(msg.joint_names).index(joint)
        base_ns = self._stamp_ns(msg.header.stamp)
        commands = []
        last_ns = -1
        for i, point in enumerate(msg.points):
            if len(point.accelerations) <= j:
                self._drop(f'points[{i}].accelerations has no entry for {joint!r}')
                return
            at_ns = base_ns + point.time_from_start.sec * NS_PER_S \
                + point.time_from_start.nanosec
            if at_ns <= last_ns:
                self._drop(f'points[{i}].time_from_start does not increase')
                return
            last_ns = at_ns
            commands.append((at_ns, float(point.accelerations[j])))
        if not commands:
            self._drop('points is empty')
            return
        self._push_all(commands, base_ns)

    def _stamp_ns(self, stamp: TimeMsg) -> int:
        """Return a header stamp [ns]; an unset (zero) one is the arrival on the physics clock."""
        stamp_ns = stamp.sec * NS_PER_S + stamp.nanosec
        return stamp_ns if stamp_ns else self._sim_clock.physics_ns

    def _push_all(self, commands: list[tuple[int, float]], stamp_ns: int) -> bool:
        """Queue (stamp [ns], accel [m/s^2]) commands of one message, all or none.

        Only ``stamp_ns``, the message's, is held to the stamp tolerance. True if queued.
        """
        reason = self._refusal(stamp_ns, commands[0][1])
        for i, (_, accel) in enumerate(commands):
            reason = reason or self._refusal(None, accel)
            if reason:
                self._drop(reason if len(commands) < 3 else f'points[{i}]: {reason}')
                return False
        mass = self._mass_kg
        now_s = self._sim_clock.physics_ns / NS_PER_S
        for at_ns, accel in commands:
            self._queue.push(BaseCommand(at_ns / NS_PER_S, accel, accel * mass), now_s=now_s)
        self._sim_clock.note_command(_steady_ns())
        return True

    def _on_force(self, msg: WrenchStamped) -> None:
        force = msg.wrench.force.x
        self._push(msg.header.stamp, force / self._mass_kg, force)

    def _push(self, stamp: TimeMsg, accel_mps2: float, force_n: float) -> None:
        stamp_ns = stamp.sec * NS_PER_S + stamp.nanosec
        if stamp_ns == 0:  # an unset header: the command holds from now
            stamp_ns = self._sim_clock.physics_ns
        reason = self._refusal(stamp_ns, accel_mps2)
        if not reason:
            try:
                self._queue.push(BaseCommand(stamp_ns / NS_PER_S, accel_mps2, force_n),
                                    now_s=self._sim_clock.physics_ns / NS_PER_S)
                self._sim_clock.note_command(_steady_ns())
                return
            except FlexlinkError as err:
                reason = str(err)
        self._drop(reason)

    def _refusal(self, stamp_ns: int | None, accel_mps2: float) -> str:
        """Why a command cannot be queued ('' if it can); a None stamp is not checked."""
        clock_ns = (self._sim_clock.clock_ns if self._config.publish_clock
                    else self.get_clock().now().nanoseconds)
        tolerance_ns = round(self._config.stamp_tolerance_s * NS_PER_S)
        if stamp_ns is not None and tolerance_ns and abs(stamp_ns - clock_ns) > tolerance_ns:
            return (f'stamp {stamp_ns / NS_PER_S:.6f} s is {(stamp_ns - clock_ns) / NS_PER_S:+.3f}'
                    f' s from the clock {clock_ns / NS_PER_S:.6f} s, beyond stamp_tolerance_s = '
                    f'{self._config.stamp_tolerance_s} s: is it on another time base (wall time '
                    'vs. the simulated /clock)?')
        if not abs(accel_mps2) <= self._config.max_abs_accel_mps2:
            return (f'|accel| {abs(accel_mps2)!r} m/s^2 is not finite or above '
                    f'max_abs_accel_mps2 = {self._config.max_abs_accel_mps2} m/s^2')
        if not self._model.is_stable(accel_mps2):
            return (f'accel {accel_mps2!r} m/s^2 is at or beyond the critical acceleration '
                    f'{self._model.critical_accel_mps2:.4g} m/s^2 (the fork would buckle)')
        return ''

    def destroy_node(self) -> None:
        """Destroy the lost-message watch's events, then the node (run_node calls this)."""
        self._loss.destroy()
        super().destroy_node()  # type: ignore[no-untyped-call]  # rclpy leaves it unannotated

    def _on_lost(self, topic: str, total: int) -> None:
        self._lost[topic] = total
        node_logger(self).warning(f'{total} {topic} commands lost before the node could read '
                                  'them (reported by the middleware)',
                                  throttle_duration_sec=WARN_THROTTLE_S)

    def _take_stranded(self) -> None:
        """Take the commands the executor left in the queues (`ros_executor.take_pending`).

        And the lost-command totals (`ros_loss.LossWatch.poll`).
        """
        self._loss.poll()
        for subscription, callback in self._subs:
            take_pending(subscription, callback)

    def _drop(self, reason: str) -> None:
        self._dropped += 1
        node_logger(self).warning(f'dropped command ({self._dropped} so far): {reason}',
                                  throttle_duration_sec=WARN_THROTTLE_S)

    # ------------------------------------------------------------------ stepping
    def _tick(self) -> None:
        clock = self._sim_clock
        node_ns = None if self._config.publish_clock else self.get_clock().now().nanoseconds
        clock.begin_tick(_steady_ns(), node_ns)
        while steps := clock.next_steps(self._newest_stamp_ns(), _steady_ns()):
            self._run(steps)
        held_ns = clock.held_clock(_steady_ns())
        if held_ns is not None:
            self._publish_clock(held_ns)
        if self._queue.late_count > self._late_seen:
            self._late_seen = self._queue.late_count
            node_logger(self).warning(
                f'{self._late_seen} commands arrived after their stamp and applied late: '
                f'raise input_delay_s (now {self._config.input_delay_s} s; it is live)',
                throttle_duration_sec=WARN_THROTTLE_S)

    def _newest_stamp_ns(self) -> int | None:
        """Return the newest stamp lockstep may step from; a velocity's zero is not final.

        From the newest velocity's stamp on the acceleration is unknown until the next
        velocity (the zero queued there is replaced), so lockstep steps only before it.
        """
        newest_s = self._queue.newest_stamp_s
        if newest_s is None:
            return None
        provisional_ns = 1 if self._config.command_type == 'twist_stamped' else 0
        return round(newest_s * NS_PER_S) - provisional_ns

    def _publish_clock(self, clock_ns: int) -> None:
        """Publish /clock at ``clock_ns``: one message refilled, as `_link_state` does."""
        msg = self._clock_msg
        msg.clock.sec, msg.clock.nanosec = divmod(clock_ns, NS_PER_S)
        self._clock_pub.publish(msg)

    def _run(self, steps: int) -> None:
        """Take ``steps`` steps from the physics time on; publish each state, and the clock."""
        start_ns, dt_ns = self._sim_clock.physics_ns, self._dt_ns
        dt_s = dt_ns / NS_PER_S
        held = [self._applied(start_ns + k * dt_ns) for k in range(steps)]
        model = self._model
        # per step: (q [m], q̇ [m/s], base position [m], velocity [m/s], tip [m], tip [m/s])
        rows: Iterable[tuple[Any, ...]]
        if steps >= BATCH_MIN_STEPS:
            result = model.simulate(np.array([h[0] for h in held]), dt_s, self._state)
            rows = zip(result.q_m[1:].tolist(), result.qd_mps[1:].tolist(),
                       result.base_position_m[1:].tolist(), result.base_velocity_mps[1:].tolist(),
                       result.tip_deflection_m[1:].tolist(),
                       result.tip_velocity_mps[1:].tolist(), strict=True)
            self._state = result.final_state()
        else:
            rows = []
            for accel_mps2, _ in held:
                state = self._state = model.step(self._state, accel_mps2, dt_s)
                q_m, qd_mps, tip_m, tip_mps = model.outputs(state)  # floats, no arrays
                rows.append((q_m, qd_mps, state.base_position_m, state.base_velocity_mps, tip_m,
                             tip_mps))
        publish_clock, wall_ns = self._config.publish_clock, _steady_ns()
        for k, ((accel_mps2, force_n), row) in enumerate(zip(held, rows, strict=True)):
            self._link_pub.publish(self._link_state(start_ns + (k + 1) * dt_ns, accel_mps2,
                                                    force_n, *row))
            clock_ns = self._sim_clock.advance(1, wall_ns)
            if publish_clock and clock_ns is not None:
                # At clock_rate_hz, not per step: every node on simulated time receives it.
                self._publish_clock(clock_ns)

    def _applied(self, time_ns: int) -> tuple[float, float]:
        """Return the (acceleration [m/s^2], force [N]) of the step starting at ``time_ns``."""
        applied = self._queue.at(time_ns / NS_PER_S)
        if applied.timed_out and not self._timed_out:
            node_logger(self).warning(
                f'no command for {self._config.command_timeout_s} s (simulated time): base '
                'acceleration 0', throttle_duration_sec=WARN_THROTTLE_S)
        self._timed_out = applied.timed_out
        accel_mps2, force_n = applied.accel_mps2, applied.force_n
        if not self._model.is_stable(accel_mps2):  # checked at push and at model changes
            self._drop(f'accel {accel_mps2!r} m/s^2 is at or beyond the critical acceleration '
                       f'{self._model.critical_accel_mps2:.4g} m/s^2 when it applies: base '
                       'acceleration 0 instead')
            accel_mps2 = force_n = 0.0
        self._accel_mps2 = accel_mps2
        return accel_mps2, force_n

    def _link_state(self, stamp_ns: int, accel_mps2: float, force_n: float, q_m: list[float],
                    qd_mps: list[float], position_m: float, velocity_mps: float, tip_m: float,
                    tip_mps: float) -> LinkState:
        """Return the state message, refilled: publish() serialises it at once, so one is reused.

        Its values are finite floats the core computed: rclpy's per-field checks are off.
        """
        model, msg = self._model, self._msg
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, NS_PER_S)
        msg.base_position, msg.base_velocity = position_m, velocity_mps
        msg.base_acceleration, msg.base_force = accel_mps2, force_n
        msg.tip_deflection, msg.tip_velocity = tip_m, tip_mps
        msg.modal_coordinates, msg.modal_velocities = q_m, qd_mps
        msg.natural_frequencies = self._natural_frequencies_hz(accel_mps2)
        msg.critical_acceleration = model.critical_accel_mps2
        msg.stable = model.is_stable(accel_mps2)
        return msg

    def _natural_frequencies_hz(self, accel_mps2: float) -> list[float]:
        """Return the natural frequencies at ``accel_mps2`` [Hz], cached (one eigh each)."""
        cached = self._frequencies_hz.get(accel_mps2)
        if cached is None:
            if len(self._frequencies_hz) >= FREQUENCY_CACHE_SIZE:
                self._frequencies_hz.clear()
            cached = self._model.natural_frequencies_hz(accel_mps2).tolist()
            self._frequencies_hz[accel_mps2] = cached
        return cached

    # ------------------------------------------------------------------ parameters
    def _changed(self, config: SimConfig, changes: Mapping[str, Any]) -> SimConfig:
        """Return the validated configuration with ``changes``; its beam model is built here.

        Raises
        ------
        BeamConfigError
            If the configuration is invalid, or the command in force or a queued one would be
            at or beyond the new model's critical acceleration.
        """
        new = dataclasses.replace(config, **changes)
        model = beam_model_from_config(new)
        held = [self._accel_mps2] + [c.accel_mps2 for c in self._queue.commands()]
        unstable = [a for a in held if not model.is_stable(a)]
        if unstable:
            msg = (f'{", ".join(changes)}: the command {unstable[0]} m/s^2, in force or queued, '
                   f'would be at or beyond the new critical acceleration '
                   f'{model.critical_accel_mps2:.4g} m/s^2')
            raise BeamConfigError(msg)
        self._built = (new, model)
        return new

    def _commit(self, old: SimConfig, new: SimConfig) -> None:
        built, self._built = self._built, None
        self._config = new
        self._model = built[1] if built is not None and built[0] == new \
            else beam_model_from_config(new)
        self._mass_kg = self._model.total_moving_mass_kg
        self._frequencies_hz = {}
        self._queue.timeout_s = new.command_timeout_s
        self._sim_clock.delay_ns = self._delay_ns(new)
        self._sim_clock.lockstep_timeout_ns = self._timeout_ns(new)
        self._sim_clock.real_time_factor = new.real_time_factor


def main(args: list[str] | None = None) -> None:
    """Run sim_node until shutdown (``ros2 run flexlink_sim sim_node``)."""
    run_node(SimNode, 'sim_node', args)
