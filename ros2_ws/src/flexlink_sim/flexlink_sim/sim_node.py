"""sim_node: the flexible fork under stamped base commands (cmd_accel, base_force -> link_state).

Parameters come from :data:`flexlink_sim.config.PARAMS` and change live with the stock tools'
semantics (:class:`flexlink_common.ros_params.LiveParameters`: a ``ros2 param load`` request is
validated as a whole). Physical parameters are live: a change rebuilds the beam model once and
keeps the current modal state (same modes, so the coordinates keep their meaning); it is
refused, with the reason, if the command in force or any queued one would be at or beyond the
new critical acceleration. ``num_modes`` and ``publish_rate_hz`` are read-only. With
``publish_clock`` the node is the time source: it publishes /clock and runs
``real_time_factor`` times faster than the wall clock; otherwise it follows its own clock (wall
time, or /clock with ``use_sim_time``). The physics runs ``input_delay_s`` behind that clock
(see :mod:`flexlink_sim.command_schedule`).

Nothing a topic or a parameter sends stops the node: a command that is not finite, absurd,
unstable, or stamped further than ``stamp_tolerance_s`` from the clock (wall time into a node
that publishes /clock, say) is dropped, counted and warned about (throttled), with both times
for a stamp; a command that turns out unstable when it applies is dropped the same way and the
base acceleration is zero instead.
"""

import dataclasses
from collections.abc import Mapping
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.time import Time

from flexlink_msgs.msg import LinkState
from flexlink_common import ros_qos as qos
from flexlink_common.ros_executor import run_node
from flexlink_common.ros_params import declare_table, LiveParameters
from flexlink_sim.beam import BeamModel
from flexlink_sim.command_schedule import BaseCommand, CommandSchedule
from flexlink_sim.config import beam_model_from_config, check_field, config_from_params
from flexlink_sim.config import PARAMS, SimConfig
from flexlink_sim.errors import BeamConfigError, FlexlinkError
from geometry_msgs.msg import AccelStamped, WrenchStamped
from rosgraph_msgs.msg import Clock as ClockMsg

NS_PER_S = 1_000_000_000
WARN_THROTTLE_S = 2.0
SIM_START_TIME_NS = NS_PER_S  # ROS reads time 0 as "unset", so simulated time starts at 1 s
WALL_TICK_S = 0.002  # wall period of the stepping loop when the node is the time source [s]
MAX_TICK_WALL_NS = 100_000_000  # a stalled tick advances at most 0.1 s of wall time [ns]


class SimNode(Node):
    """Integrate the beam core at ``publish_rate_hz`` and publish every state."""

    def __init__(self, **kwargs: Any) -> None:
        """Build the node; ``kwargs`` are rclpy Node's (``namespace``, ``context``, ...)."""
        super().__init__('sim_node', **kwargs)
        self._config = config_from_params(declare_table(self, PARAMS))  # invalid: no start
        self._model = beam_model_from_config(self._config)
        self._built: tuple[SimConfig, BeamModel] | None = None  # the newest validated change
        self._state = self._model.static_state(0.0)
        self._schedule = CommandSchedule(self._config.command_timeout_s)
        self._dt_ns = round(NS_PER_S / self._config.publish_rate_hz)
        self._clock_period_ns = round(NS_PER_S / self._config.clock_rate_hz)
        self._late_seen = 0
        self._dropped = 0
        self._accel_mps2 = 0.0  # command of the last step [m/s^2]
        self._timed_out = False
        self._link_pub = self.create_publisher(LinkState, 'link_state', qos.STATE_QOS,
                                               qos_overriding_options=qos.overridable())
        depth = qos.command_qos()
        self._lost = {'cmd_accel': 0, 'base_force': 0}  # reported by the middleware
        self.create_subscription(AccelStamped, 'cmd_accel', self._on_accel, depth,
                                 qos_overriding_options=qos.overridable(),
                                 event_callbacks=qos.lost_counter(
                                     lambda n: self._on_lost('cmd_accel', n)))
        self.create_subscription(WrenchStamped, 'base_force', self._on_force, depth,
                                 qos_overriding_options=qos.overridable(),
                                 event_callbacks=qos.lost_counter(
                                     lambda n: self._on_lost('base_force', n)))
        if self._config.publish_clock:
            self._clock_pub = self.create_publisher(ClockMsg, '/clock', qos.CLOCK_QOS)
            self._wall = Clock(clock_type=ClockType.STEADY_TIME)
            self._wall_last_ns = self._wall.now().nanoseconds
            self._command_wall_ns = self._clock_wall_ns = self._wall_last_ns
            self._clock_ns = SIM_START_TIME_NS
            self.create_timer(WALL_TICK_S, self._tick, clock=self._wall)
        else:
            self._clock_ns = self.get_clock().now().nanoseconds
            self.create_timer(self._dt_ns / NS_PER_S, self._tick)
        self._physics_ns = self._clock_ns - self._delay_ns()
        self._target_ns = self._physics_ns
        self._params = LiveParameters(self, PARAMS, self._config, self._changed, check_field,
                                      self._commit)

    def _delay_ns(self) -> int:
        return round(self._config.input_delay_s * NS_PER_S)

    # ------------------------------------------------------------------ commands
    def _on_accel(self, msg: AccelStamped) -> None:
        accel = msg.accel.linear.x
        self._push(msg.header.stamp, accel, accel * self._model.total_moving_mass_kg)

    def _on_force(self, msg: WrenchStamped) -> None:
        force = msg.wrench.force.x
        self._push(msg.header.stamp, force / self._model.total_moving_mass_kg, force)

    def _push(self, stamp, accel_mps2: float, force_n: float) -> None:
        stamp_ns = stamp.sec * NS_PER_S + stamp.nanosec
        if stamp_ns == 0:  # an unset header: the command holds from now
            stamp_ns = self._physics_ns
        reason = self._refusal(stamp_ns, accel_mps2)
        if not reason:
            try:
                self._schedule.push(BaseCommand(stamp_ns / NS_PER_S, accel_mps2, force_n),
                                    now_s=self._physics_ns / NS_PER_S)
                if self._config.publish_clock:
                    self._command_wall_ns = self._wall.now().nanoseconds
                return
            except FlexlinkError as err:
                reason = str(err)
        self._drop(reason)

    def _refusal(self, stamp_ns: int, accel_mps2: float) -> str:
        """Why a command cannot be queued ('' if it can)."""
        clock_ns = (self._clock_ns if self._config.publish_clock
                    else self.get_clock().now().nanoseconds)
        tolerance_ns = round(self._config.stamp_tolerance_s * NS_PER_S)
        if tolerance_ns and abs(stamp_ns - clock_ns) > tolerance_ns:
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

    def _on_lost(self, topic: str, total: int) -> None:
        self._lost[topic] = total
        self.get_logger().warning(f'{total} {topic} commands lost before the node could read '
                                  'them (reported by the middleware)',
                                  throttle_duration_sec=WARN_THROTTLE_S)

    def _drop(self, reason: str) -> None:
        self._dropped += 1
        self.get_logger().warning(f'dropped command ({self._dropped} so far): {reason}',
                                  throttle_duration_sec=WARN_THROTTLE_S)

    # ------------------------------------------------------------------ stepping
    def _tick(self) -> None:
        if self._config.publish_clock:
            wall_ns = self._wall.now().nanoseconds
            elapsed_ns = min(wall_ns - self._wall_last_ns, MAX_TICK_WALL_NS)
            self._wall_last_ns = wall_ns
            self._target_ns = max(self._target_ns, self._physics_ns) \
                + round(elapsed_ns * self._config.real_time_factor)
            target_ns = self._target_ns
        else:
            target_ns = self.get_clock().now().nanoseconds - self._delay_ns()
        while self._physics_ns + self._dt_ns <= target_ns:
            if self._held_by_lockstep():
                self._target_ns = self._physics_ns  # paused: no catching up afterwards
                if wall_ns - self._clock_wall_ns > self._clock_period_ns:
                    # Held time still has to reach nodes that start now: repeat it.
                    self._publish_clock(self._clock_ns, wall_ns)
                break
            self._step()
            clock_ns = self._physics_ns + self._delay_ns()
            if self._config.publish_clock and clock_ns >= self._clock_ns + self._clock_period_ns:
                # At clock_rate_hz, not per step: every node on simulated time receives it.
                self._publish_clock(clock_ns, self._wall.now().nanoseconds)
        if self._schedule.late_count > self._late_seen:
            self._late_seen = self._schedule.late_count
            self.get_logger().warning(
                f'{self._late_seen} commands arrived after their stamp and applied late: '
                f'raise input_delay_s (now {self._config.input_delay_s} s; it is live)',
                throttle_duration_sec=WARN_THROTTLE_S)

    def _publish_clock(self, clock_ns: int, wall_ns: int) -> None:
        self._clock_ns, self._clock_wall_ns = clock_ns, wall_ns
        self._clock_pub.publish(ClockMsg(clock=_time_msg(clock_ns)))

    def _held_by_lockstep(self) -> bool:
        """True if lockstep waits for a command covering the next step.

        Commands of one stream arrive in stamp order, so once a stamp at or after the physics
        time has arrived, no earlier command can still come: stepping is safe. Time also waits
        for the first command, however long it takes, so a controller that starts late (a slow
        start on a loaded machine) misses nothing; once no command has come for
        lockstep_timeout_s (wall time), time runs free (the stream has ended).
        """
        if not (self._config.publish_clock and self._config.lockstep):
            return False
        newest_s = self._schedule.newest_stamp_s
        if newest_s is None:
            return True
        if round(newest_s * NS_PER_S) >= self._physics_ns:
            return False
        silent_ns = self._wall.now().nanoseconds - self._command_wall_ns
        return silent_ns < self._config.lockstep_timeout_s * NS_PER_S

    def _step(self) -> None:
        applied = self._schedule.at(self._physics_ns / NS_PER_S)
        if applied.timed_out and not self._timed_out:
            self.get_logger().warning(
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
        self._state = self._model.step(self._state, accel_mps2, self._dt_ns / NS_PER_S)
        self._physics_ns += self._dt_ns
        self._link_pub.publish(self._link_state(accel_mps2, force_n))

    def _link_state(self, accel_mps2: float, force_n: float) -> LinkState:
        state, model = self._state, self._model
        msg = LinkState(
            base_position=state.base_position_m, base_velocity=state.base_velocity_mps,
            base_acceleration=accel_mps2, base_force=force_n,
            tip_deflection=model.tip_deflection_m(state.q_m),
            tip_velocity=model.tip_velocity_mps(state.qd_mps),
            modal_coordinates=state.q_m.tolist(), modal_velocities=state.qd_mps.tolist(),
            natural_frequencies=model.natural_frequencies_hz(accel_mps2).tolist(),
            critical_acceleration=model.critical_accel_mps2, stable=model.is_stable(accel_mps2))
        msg.header.stamp = _time_msg(self._physics_ns)
        msg.header.frame_id = 'fork_base'
        return msg

    # ------------------------------------------------------------------ parameters
    def _changed(self, config: SimConfig, changes: Mapping[str, Any]) -> SimConfig:
        """A validated configuration with ``changes``; its beam model is built once, here.

        Raises
        ------
        BeamConfigError
            If the configuration is invalid, or the command in force or a queued one would be
            at or beyond the new model's critical acceleration.
        """
        new = dataclasses.replace(config, **changes)
        model = beam_model_from_config(new)
        held = [self._accel_mps2] + [c.accel_mps2 for c in self._schedule.commands()]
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
        self._schedule.timeout_s = new.command_timeout_s


def _time_msg(stamp_ns: int):
    return Time(nanoseconds=stamp_ns).to_msg()


def main(args: list[str] | None = None) -> None:
    run_node(SimNode, 'sim_node', args)
