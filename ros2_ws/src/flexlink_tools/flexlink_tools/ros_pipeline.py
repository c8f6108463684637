r"""One closed-loop run through real processes over DDS, recorded to a bag (a launch, by hand).

    command_generator -> cmd_accel_raw -> shaper_node -> cmd_accel -> sim_node -> link_state
                                   \______________ recorder (all four topics) ______________/

on the run's interface (:mod:`flexlink_tools.command_interfaces`): the drawing is ``accel``;
``twist`` is the same on cmd_vel_raw / cmd_vel (TwistStamped), ``trajectory`` has
trajectory_shaper_node between joint_trajectory_raw and joint_trajectory (the whole motion
in one JointTrajectory).

Every node runs in the run's namespace; sim_node is the time source (a clock faster than real
time, on the run's own ``/<name>/clock``: ``/clock`` remapped in every node of the run) and the
others follow it (``use_sim_time``), so a run takes seconds and its result does not depend on
the machine's speed: sim_node applies each command at its stamp (physics ``input_delay_s``
behind the clock it publishes). The start order makes sure nothing is missed: every process
starts at once, but the generator's motion waits until its own topic has all its subscribers
(``wait_for_subscribers``), the last of which is this process's watcher, made only once the
others are connected and the shaper has the clock. Runs of different names can be started
side by side (:func:`run_in_sequence` starts the next while one goes).

Each process can run elsewhere (:class:`Placement`: a command prefix and environment);
:func:`run_across_hosts` puts shaper_node on one network namespace and the rest on another,
two "hosts" joined by a veth pair (:mod:`flexlink_tools.netns`). Or every node of the run can
run in this process instead (``in_process``): each in a thread and a Context of its own
(:class:`flexlink_common.ros_node_thread.NodeThread`), built from the same arguments its
executable would get, talking to the others over DDS all the same, at a fraction of the CPU
(no process per node to start and to wake for each message; docs/design/test_suite.md has the
figures).
"""

import dataclasses
import importlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Generator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, cast

import rclpy
from flexlink_common.param_table import ParamValue, override_args
from flexlink_common.ros_executor import make_executor
from flexlink_common.ros_node_thread import NodeThread
from flexlink_msgs.msg import ShaperStatus
from flexlink_sim.config import SimConfig
from geometry_msgs.msg import AccelStamped, TwistStamped
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import JointTrajectory

from flexlink_tools.command_interfaces import DEFAULT_INTERFACE, INTERFACES
from flexlink_tools.errors import FlexlinkError
from flexlink_tools.netns import TwoHosts
from flexlink_tools.processes import RosProcess

NS_PER_S = 1_000_000_000
SIM_START_S = 1.0  # sim_node's first simulated instant [s] (ROS reads 0 as "unset")
CONNECT_TIMEOUT_S = 30.0  # wall time allowed for discovery [s]
RUN_TIMEOUT_FACTOR = 20.0  # a run may take this many times its ideal wall time [-]
RUN_TIMEOUT_MIN_S = 300.0  # ... and at least this long on a loaded machine [s, wall]
# A run whose clock stands still this long is stuck (lockstep waits LOCKSTEP_TIMEOUT_S for a
# late command, then runs on) [s, wall]
STALL_TIMEOUT_S = 30.0
GENERATOR_START_DELAY_S = 0.0  # lockstep holds time until the first command: start at once
LOCKSTEP_TIMEOUT_S = 10.0  # wall time sim_node waits for a late command mid-stream [s]
# sim_node runs in lockstep with the command stream (it never simulates past the newest command
# stamp), so a slow or loaded machine slows the run down instead of changing its result. The
# clock leads the physics by a few command periods: enough for the controller to publish ahead,
# less than shaper_node's max_interp_gap_s, so that its tail never starts mid-stream.
SIM_INPUT_DELAY_S = 0.04  # [s]
SIM_CLOCK_RATE_HZ = 50.0  # /clock rate: every node on simulated time wakes up at it [Hz]
COMMAND_TIMEOUT_S = 0.5  # sim_node's command timeout: tolerates a loaded machine [s]
# Without a command stream to pace it (a trajectory arrives whole) sim_node runs at the
# real-time factor, publishing link_state at its 500 Hz times that: 2 kHz at 4x, which the
# recorder keeps up with on a loaded 2-core machine; at 20x (10 kHz) it fell behind and did not
# close its bag within the stop timeout.
UNPACED_MAX_REAL_TIME_FACTOR = 4.0  # [-]
# A stalled recorder makes link_state and the raw command wait instead of being dropped: the
# writers' queues (sim_node's, the generator's) and the recorder's reader queues hold this much
# wall time of them at the run's pace. The nodes' default writer depth, 100, is 0.02 s of
# link_state at 10x; Fast DDS drops a reliable keep-last sample once the writer's history is
# full, acknowledged or not, and the reader counts it as lost.
QUEUE_BUFFER_S = 2.0  # [s, wall]
MIN_QUEUE_DEPTH = 1000  # the recorder's own default [messages]


#: Fast DDS profile variables (2.x and 3.x names): the test harness and scripts/flexlink point
#: them at a loopback-only profile, which a process on another "host" must not inherit.
FAST_DDS_PROFILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def _process_env(extra: Mapping[str, str]) -> dict[str, str]:
    """Return this process's environment with ``extra``; over SUBNET without the profile."""
    env = {**os.environ, **extra}
    if extra.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'SUBNET':
        for var in FAST_DDS_PROFILE_VARS:
            env.pop(var, None)
    return env


class PipelineError(FlexlinkError, RuntimeError):
    """A process of the run died, or the graph did not connect in time."""


#: The message classes of the interfaces' commands, by ROS type name.
_MSG_TYPES: dict[str, type] = {
    'geometry_msgs/msg/AccelStamped': AccelStamped,
    'geometry_msgs/msg/TwistStamped': TwistStamped,
    'trajectory_msgs/msg/JointTrajectory': JointTrajectory,
}


@dataclass(frozen=True)
class RunSpec:
    """One closed-loop run.

    Attributes
    ----------
    name : str
        Namespace of the run's nodes and name of its bag folder.
    shaper : mapping
        Parameters of the interface's shaper node (shaper_node, trajectory_shaper_node),
        e.g. ``{'shaper_type': 'zv', 'frequencies_hz': [1.46]}``; the interface's
        ``command_type`` is added.
    generator : mapping
        command_generator parameters (profile, accel_mps2, ramp_s, hold_s, rate_hz).
    sim : mapping
        Extra sim_node parameters (the beam; modal damping).
    record_s : float
        Simulated time recorded after the motion starts [s], > 0.
    real_time_factor : float
        Simulated seconds per wall second [-], > 0, an upper bound (lockstep lets the nodes
        set the pace); at most `UNPACED_MAX_REAL_TIME_FACTOR` on an interface that is not
        ``paced``.
    extra_nodes : tuple of (package, executable, parameters)
        Further nodes of the run, started with shaper_node (on simulated time, in the run's
        namespace).
    extra_subscribers : mapping
        Subscribers they add, by relative topic, that must be connected before the motion.
    record_topics : str
        The recorder's ``topics``; '' for the interface's four.
    interface : str
        How the command travels: a key of
        :data:`flexlink_tools.command_interfaces.INTERFACES` (``accel``, ``twist``,
        ``trajectory``).
    """

    name: str
    shaper: Mapping[str, object] = field(default_factory=dict)
    generator: Mapping[str, object] = field(default_factory=dict)
    sim: Mapping[str, object] = field(default_factory=dict)
    record_s: float = 12.0
    real_time_factor: float = 2.0
    extra_nodes: tuple[tuple[str, str, Mapping[str, object]], ...] = ()
    extra_subscribers: Mapping[str, int] = field(default_factory=dict)
    record_topics: str = ''
    interface: str = DEFAULT_INTERFACE


@dataclass(frozen=True)
class Placement:
    """Where one process of a run runs.

    Attributes
    ----------
    prefix : tuple of str
        Command that runs the executable (it must exec it), e.g. ``ip netns exec NAME``.
    env : mapping
        Environment entries over this process's own.
    """

    prefix: tuple[str, ...] = ()
    env: Mapping[str, str] = field(default_factory=dict)


def _param_args(params: Mapping[str, object]) -> list[str]:
    """``-p name:=value`` arguments (`flexlink_common.param_table.override_args`); lists too."""
    values = {name: tuple(v) if isinstance(v, list) else v for name, v in params.items()}
    return override_args(cast(Mapping[str, ParamValue], values))


#: The node class of each executable a run can start, for a run in this process: module,
#: class, and the method its main() hands to run_node (None: run_node spins it).
NODE_CLASSES: dict[str, tuple[str, str, str | None]] = {
    'recorder': ('flexlink_tools.recorder_node', 'Recorder', 'record'),
    'shaper_node': ('flexlink_shaper.shaper_node', 'ShaperNode', None),
    'trajectory_shaper_node': ('flexlink_shaper.trajectory_shaper_node', 'TrajectoryShaperNode',
                               None),
    'sim_node': ('flexlink_sim.sim_node', 'SimNode', None),
    'command_generator': ('flexlink_tools.command_generator_node', 'CommandGenerator', 'run'),
    'identifier_node': ('flexlink_tools.identifier_node', 'IdentifierNode', None),
}


class _RunNode(Protocol):
    """A node of a run, in a process (`RosProcess`) or a thread (`NodeThread`)."""

    name: str

    def poll(self) -> int | None: ...
    def log(self) -> str: ...
    def request_stop(self) -> None: ...
    def stop(self) -> int: ...


def node_thread(package: str, executable: str, ros_args: Sequence[str]) -> NodeThread[Node]:
    """Start ``executable``'s node in a thread of this process with its ``--ros-args``.

    Raises
    ------
    PipelineError
        If the executable has no entry in `NODE_CLASSES`.
    """
    if executable not in NODE_CLASSES:
        msg = (f'{package}/{executable} cannot run in this process (it runs: '
               f'{", ".join(sorted(NODE_CLASSES))})')
        raise PipelineError(msg)
    module, class_name, run_name = NODE_CLASSES[executable]
    node_class = getattr(importlib.import_module(module), class_name)
    run = None if run_name is None else getattr(node_class, run_name)
    cli_args = ['--ros-args', *ros_args]
    return NodeThread(f'{package}/{executable}',
                      lambda context: node_class(context=context, cli_args=cli_args), run)


class _Graph:
    """A private node that watches the graph and the clock.

    Spun by the EventsExecutor: every /clock message wakes it, and the single-threaded
    executor rebuilds its wait set at each wakeup (docs/design/test_suite.md has the cost).
    """

    def __init__(self, clock_topic: str) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('flexlink_pipeline', context=self.context)
        self.executor = make_executor('events', context=self.context)
        self.executor.add_node(self.node)
        self.clock_s = 0.0
        self.motion_start_s: float | None = None
        self.shaper_has_clock = False
        self._commands: Subscription | None = None  # of `watch_commands`, until the first
        self.node.create_subscription(Clock, clock_topic, self._on_clock,
                                      QoSProfile(depth=1,
                                                 reliability=ReliabilityPolicy.BEST_EFFORT))

    def watch_status(self, topic: str) -> None:
        """Note whether the shaper's status on ``topic`` says it has the clock."""
        self.node.create_subscription(ShaperStatus, topic, self._on_status, 10)

    def _on_status(self, msg: ShaperStatus) -> None:
        self.shaper_has_clock = not msg.clock_waiting

    def watch_commands(self, topic: str, msg_type: type) -> None:
        """Note the stamp of the first command on ``topic``: the start of the motion.

        The subscription goes once that stamp is known (`_spin_once`): every later command
        would wake this process's executor for nothing, 12,000 times in the auto-retune run.
        """
        self._commands = self.node.create_subscription(msg_type, topic, self._on_command, 10)

    def _on_clock(self, msg: Clock) -> None:
        self.clock_s = msg.clock.sec + msg.clock.nanosec / NS_PER_S

    def _on_command(self, msg: AccelStamped | TwistStamped | JointTrajectory) -> None:
        if self.motion_start_s is None:
            self.motion_start_s = msg.header.stamp.sec + msg.header.stamp.nanosec / NS_PER_S

    def spin_until(self, condition: Callable[[], bool], timeout_s: float,
                   check: Callable[[], None]) -> bool:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                return False
            check()
            self._spin_once()
        return True

    def _spin_once(self) -> None:
        self.executor.spin_once(timeout_sec=0.05)
        if self._commands is not None and self.motion_start_s is not None:
            self.node.destroy_subscription(self._commands)
            self._commands = None

    def spin_while_moving(self, condition: Callable[[], bool], stall_s: float, cap_s: float,
                          check: Callable[[], None]) -> bool:
        """Spin until ``condition()``; False if the clock stands still or the run takes long.

        False once the clock stood still ``stall_s`` [s] of wall time, or after ``cap_s`` [s]
        in all: a loaded machine slows a run down, a stuck one stops it.
        """
        start = moved_at = time.monotonic()
        seen = self.clock_s
        while not condition():
            now = time.monotonic()
            if self.clock_s != seen:
                seen, moved_at = self.clock_s, now
            if now > moved_at + stall_s or now > start + cap_s:
                return False
            check()
            self._spin_once()
        return True

    def close(self) -> None:
        """Shut the node and its context down (idempotent)."""
        if not self.context.ok():
            return
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def real_time_factor(spec: RunSpec) -> float:
    """Return the real-time factor sim_node runs `spec` at [-] (see `RunSpec`)."""
    if INTERFACES[spec.interface].paced:
        return spec.real_time_factor
    return min(spec.real_time_factor, UNPACED_MAX_REAL_TIME_FACTOR)


def queue_depth(spec: RunSpec, rate_hz: float) -> int:
    """Return the depth that holds `QUEUE_BUFFER_S` of a `rate_hz` topic of `spec`'s run.

    Parameters
    ----------
    spec : RunSpec
        The run (its real-time factor).
    rate_hz : float
        The topic's rate in simulated time [Hz].

    Returns
    -------
    int
        The depth [messages], at least `MIN_QUEUE_DEPTH`.
    """
    return max(MIN_QUEUE_DEPTH, math.ceil(QUEUE_BUFFER_S * rate_hz * real_time_factor(spec)))


def run_closed_loop(spec: RunSpec, run_dir: Path,
                    progress: Callable[[float], None] | None = None,
                    placement: Mapping[str, Placement] | None = None,
                    during: Callable[[Node, float, float], None] | None = None,
                    in_process: bool = False) -> Path:
    """Run ``spec`` and return its bag folder ``run_dir / spec.name``.

    ``ClosedLoopRun(spec, run_dir, placement, in_process).finish(progress, during)``: see
    :class:`ClosedLoopRun` for the parameters and errors.
    """
    return ClosedLoopRun(spec, run_dir, placement, in_process).finish(progress, during)


class ClosedLoopRun:
    """One run's processes, started; :meth:`finish` runs the motion and stops them.

    Every process of the run starts at construction; the motion waits for :meth:`finish`. The
    run's nodes keep time by its own clock topic, ``/<name>/clock`` (``/clock`` remapped), so
    a run can start while another one goes: its nodes' start-up and discovery overlap the
    other's motion (:func:`run_in_sequence`).

    Parameters
    ----------
    spec : RunSpec
        The run.
    run_dir : Path
        Folder of the run's bags and process logs (created if missing).
    placement : mapping, optional
        :class:`Placement` by executable name (``recorder``, ``shaper_node`` or
        ``trajectory_shaper_node``, ``sim_node``, ``command_generator``); default: here,
        with this process's environment. This process must reach all of them over DDS (it
        watches the graph and the clock).
    in_process : bool, optional
        Run every node in a thread of this process instead of a process of its own
        (:func:`node_thread`; not with ``placement``). The node's log lines then go to this
        process's stderr, and a failure's message ends with the node's last line or traceback.

    Raises
    ------
    PipelineError
        If the spec cannot run (a lockstep lead too short for the controller, an unknown
        interface, a placement in this process); :meth:`finish` raises it if a process dies,
        the graph does not connect, or the run does not finish in time, with a message that
        names the process and ends with the tail of its log.
    """

    def __init__(self, spec: RunSpec, run_dir: Path,
                 placement: Mapping[str, Placement] | None = None,
                 in_process: bool = False) -> None:
        self.spec = spec
        self.ns = ns = f'/{spec.name}'
        self.bag = run_dir / spec.name
        self._logs = run_dir / 'logs'
        self._placement = placement or {}
        self._in_process = in_process
        self._procs: list[_RunNode] = []
        if in_process and self._placement:
            msg = (f'{ns}: a run in this process has no placement, got one for '
                   f'{sorted(self._placement)}')
            raise PipelineError(msg)
        rate_hz = float(spec.generator.get('rate_hz', 100.0))  # type: ignore[arg-type]
        self._lead_s = float(spec.sim.get('input_delay_s',  # type: ignore[arg-type]
                                          SIM_INPUT_DELAY_S))
        if 1.0 / rate_hz + 1.0 / SIM_CLOCK_RATE_HZ >= self._lead_s:
            # In lockstep the clock leads the newest command by lead_s: the controller's next
            # sample must fall inside that lead (within a clock tick), or time never moves.
            msg = (f'{ns}: a {rate_hz} Hz controller needs input_delay_s > '
                   f'{1.0 / rate_hz + 1.0 / SIM_CLOCK_RATE_HZ:.3g} s in lockstep, got '
                   f'{self._lead_s} s')
            raise PipelineError(msg)
        interface = INTERFACES.get(spec.interface)
        if interface is None:
            msg = f'{ns}: interface must be one of {sorted(INTERFACES)}, got {spec.interface!r}'
            raise PipelineError(msg)
        self._interface = interface
        self._graph = _Graph(f'{ns}/clock')
        self._graph.watch_status(f'{ns}/{interface.status_topic}')
        try:
            self._start_processes(rate_hz)
        except BaseException:
            self._stop()
            raise

    def _start(self, package: str, exe: str, params: Mapping[str, object],
               extra: list[str]) -> None:
        remap = ['-r', f'__ns:={self.ns}', '-r', f'/clock:={self.ns}/clock']
        ros_args = [*remap, *extra, *_param_args(params)]
        if self._in_process:
            self._procs.append(node_thread(package, exe, ros_args))
            return
        where = self._placement.get(exe, Placement())
        self._procs.append(RosProcess(package, exe, ros_args,
                                      self._logs / f'{self.spec.name}-{exe}.log',
                                      env=_process_env(where.env), prefix=where.prefix))

    def _start_processes(self, rate_hz: float) -> None:
        spec, ns, interface = self.spec, self.ns, self._interface
        sim_time = ['-p', 'use_sim_time:=true']
        topics = spec.record_topics or interface.record_topics
        state_depth = queue_depth(spec, float(spec.sim.get(  # type: ignore[arg-type]
            'publish_rate_hz', SimConfig().publish_rate_hz)))
        command_depth = queue_depth(spec, rate_hz)
        self._start('flexlink_tools', 'recorder',
                    {'output_dir': str(self.bag), 'topics': topics,
                     'queue_depth': max(state_depth, command_depth)}, sim_time)
        self._start('flexlink_shaper', interface.shaper_executable,
                    {**interface.shaper_params, **spec.shaper}, sim_time)
        for package, exe, params in spec.extra_nodes:
            self._start(package, exe, params, sim_time)
        sim = {'publish_clock': True, 'real_time_factor': real_time_factor(spec),
               'input_delay_s': SIM_INPUT_DELAY_S, 'command_timeout_s': COMMAND_TIMEOUT_S,
               'clock_rate_hz': SIM_CLOCK_RATE_HZ, 'lockstep': True,
               'lockstep_timeout_s': LOCKSTEP_TIMEOUT_S, 'command_type': interface.sim_type,
               f'qos_overrides.{ns}/link_state.publisher.depth': state_depth, **spec.sim}
        self._start('flexlink_sim', 'sim_node', sim, [])
        # The generator starts with the others, so that its start-up overlaps theirs; its
        # subscribers: the shaper, the recorder, any extra one, and this process's watcher,
        # which comes last (finish).
        raw_readers = 3 + spec.extra_subscribers.get(interface.raw_topic, 0)
        generator = {'start_delay_s': GENERATOR_START_DELAY_S,
                     'wait_for_subscribers': raw_readers, 'duration_s': spec.record_s + 1.0,
                     f'qos_overrides.{ns}/{interface.raw_topic}.publisher.depth': command_depth,
                     'command_type': interface.generator_type, **spec.generator}
        self._start('flexlink_tools', 'command_generator', generator, sim_time)

    def _check(self) -> None:
        for proc in self._procs:
            # one reading of the status: the generator may exit between two
            code = proc.poll()
            if code is None or (proc.name == 'flexlink_tools/command_generator' and code == 0):
                continue  # running, or the generator with its profile done
            tail = '\n'.join(proc.log().splitlines()[-15:])
            msg = f'{proc.name} in {self.ns} exited with {code}:\n{tail}'
            raise PipelineError(msg)

    def finish(self, progress: Callable[[float], None] | None = None,
               during: Callable[[Node, float, float], None] | None = None) -> Path:
        """Run the motion, stop the processes, return the bag folder.

        Parameters
        ----------
        progress : callable, optional
            Called with the fraction done [-] while the run goes.
        during : callable, optional
            Called while the run goes with this process's node, the physics time and the
            motion start [s], e.g. to change a parameter of a node mid-run.

        Raises
        ------
        PipelineError
            If a process dies, the graph does not connect, or the run does not finish in
            time, or the recorder fails to close its bag.
        """
        try:
            self._go(progress, during)
        finally:
            status = self._stop()
        if status != 0:
            msg = f'{self.ns}: the recorder exited with {status}:\n{self._procs[0].log()[-2000:]}'
            raise PipelineError(msg)
        return self.bag

    def _go(self, progress: Callable[[float], None] | None,
            during: Callable[[Node, float, float], None] | None) -> None:
        spec, ns, interface, graph = self.spec, self.ns, self._interface, self._graph
        count = graph.node.count_subscribers
        shaped = f'{ns}/{interface.shaped_topic}'
        # The shaped command: recorder and sim_node, and the shaper publishing it; the
        # others: the recorder.
        needed = {interface.shaped_topic: 2, 'link_state': 1, interface.status_topic: 1}
        connected = graph.spin_until(
            lambda: all(count(f'{ns}/{topic}') >= n for topic, n in needed.items())
            and graph.node.count_publishers(shaped) >= 1
            and all(count(f'{ns}/{topic}') >= needed.get(topic, 0) + n
                    for topic, n in spec.extra_subscribers.items()),
            CONNECT_TIMEOUT_S, self._check)
        if not connected:
            msg = (f'{ns}: recorder, {interface.shaper_executable} and sim_node did not '
                   'connect')
            raise PipelineError(msg)
        # In lockstep a first command the shaper drops (no clock yet: sim_node's comes best
        # effort, later over a slow link) stops the run: sim_node waits for it, the generator
        # for the clock.
        if not graph.spin_until(lambda: graph.shaper_has_clock, CONNECT_TIMEOUT_S,
                                self._check):
            msg = f'{ns}: {interface.shaper_executable} got no clock from sim_node'
            raise PipelineError(msg)
        # The watcher of the raw command completes the generator's subscribers: the motion
        # starts now, with everything connected and timed.
        graph.watch_commands(f'{ns}/{interface.raw_topic}', _MSG_TYPES[interface.msgtype])
        ideal_s = (GENERATOR_START_DELAY_S + spec.record_s) / real_time_factor(spec)
        lead_s = self._lead_s

        def done() -> bool:
            # The motion starts when the generator first reads the clock (discovery decides
            # when): the run ends record_s after that, on the physics' time.
            start_s = graph.motion_start_s
            if start_s is None:
                return False
            physics_s = graph.clock_s - lead_s  # sim_node's input_delay_s
            if during is not None:
                during(graph.node, physics_s, start_s)
            if progress is not None:
                progress(min(1.0, max(0.0, (physics_s - start_s) / spec.record_s)))
            return physics_s >= start_s + spec.record_s

        if not graph.spin_while_moving(done, STALL_TIMEOUT_S,
                                       max(RUN_TIMEOUT_MIN_S, RUN_TIMEOUT_FACTOR * ideal_s),
                                       self._check):
            msg = (f'{ns}: the run did not finish in time (simulated time {graph.clock_s:.3f} s, '
                   f'motion start {graph.motion_start_s} s)')
            raise PipelineError(msg)

    def _stop(self) -> int:
        """Stop every process (idempotent); return the recorder's exit status (0 if none)."""
        self._graph.close()
        # The writers (generator, sim_node, shaper_node) together, then the recorder (it
        # closes the bag). Each writer, stopped, waits until its readers have acknowledged
        # what it sent (run_node's hand-over), at the middleware's heartbeat pace: together,
        # the run waits for one of those, not for three in a row. Before the nodes handed
        # over, a writer that exited took with it what a lagging recorder had not
        # acknowledged (stopped together, a 10x run lost its last 1.8 s of link_state so).
        procs = self._procs
        writers = procs[:0:-1]
        for proc in writers:
            proc.request_stop()
        for proc in writers:
            proc.stop()
        return procs[0].stop() if procs else 0

    def abort(self) -> None:
        """Stop the processes of a run that will not be finished."""
        self._stop()


def run_in_sequence(specs: Sequence[RunSpec], run_dir: Path,
                    progress: Callable[[int], Callable[[float], None] | None] | None = None,
                    in_process: bool = False) -> Generator[Path, None, None]:
    """Run ``specs`` one after the other, each started while the one before goes.

    Yields each run's bag folder as soon as it is finished, so that the caller can work on it
    while the next one goes; ``progress(i)`` gives run i's progress callback. A run that
    fails raises :class:`PipelineError` and stops the run started behind it; so does closing
    the generator early. Two runs side by side need names of their own (their namespaces).
    ``in_process``: every node in this process (:class:`ClosedLoopRun`).
    """
    names = [spec.name for spec in specs]
    if len(set(names)) != len(names):
        msg = f'runs in sequence need distinct names, got {names}'
        raise PipelineError(msg)
    started: ClosedLoopRun | None = None
    try:
        for i, spec in enumerate(specs):
            current = started or ClosedLoopRun(spec, run_dir, in_process=in_process)
            started = None
            if i + 1 < len(specs):
                started = ClosedLoopRun(specs[i + 1], run_dir, in_process=in_process)
            yield current.finish(None if progress is None else progress(i))
    finally:
        if started is not None:
            started.abort()


#: Executables of a run on the second host in :func:`run_across_hosts`; the rest on the first.
SECOND_HOST_EXECUTABLES = frozenset({'shaper_node'})
RUN_EXECUTABLES = ('recorder', 'shaper_node', 'sim_node', 'command_generator')
STOP_TIMEOUT_S = 30.0  # wall time the run on the first host gets to stop its processes [s]


def run_across_hosts(spec: RunSpec, run_dir: Path, hosts: TwoHosts, domain_id: int,
                     progress: Callable[[float], None] | None = None) -> Path:
    """:func:`run_closed_loop` with shaper_node on ``hosts.b``, the rest on ``hosts.a``.

    Every process discovers the others over the veth pair only (:meth:`TwoHosts.ros_env`), on
    ROS domain ``domain_id``. The run itself, with its graph watcher, goes in a child process
    on ``hosts.a`` (``python -m flexlink_tools.ros_pipeline JOB``): a DDS participant must be
    created in a process that has seen only that namespace, since Fast DDS keeps the network
    interfaces it found first for the whole process. The child reports its progress and
    result as JSON lines; its stderr goes to ``<run_dir>/logs/<name>-run.log``.

    Returns the bag folder; raises :class:`PipelineError` for what :func:`run_closed_loop`
    raises in the child, or if the child fails otherwise.
    """
    def where(exe: str) -> Placement:
        host = hosts.b if exe in SECOND_HOST_EXECUTABLES else hosts.a
        return Placement(host.prefix, hosts.ros_env(host, domain_id))

    logs = run_dir / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    job = logs / f'{spec.name}-run.json'
    job.write_text(json.dumps({
        'spec': dataclasses.asdict(spec), 'run_dir': str(run_dir),
        'placement': {exe: dataclasses.asdict(where(exe)) for exe in RUN_EXECUTABLES}}))
    log_path = logs / f'{spec.name}-run.log'
    result: dict[str, str] = {}
    with log_path.open('wb') as log:
        child = subprocess.Popen(
            [*hosts.a.prefix, sys.executable, '-m', 'flexlink_tools.ros_pipeline', str(job)],
            stdout=subprocess.PIPE, stderr=log, text=True, start_new_session=True,
            env=_process_env(hosts.ros_env(hosts.a, domain_id)))
        try:
            assert child.stdout is not None
            for line in child.stdout:
                report = _json_object(line)
                if 'progress' in report and progress is not None:
                    progress(float(report['progress']))
                elif 'bag' in report or 'error' in report:
                    result = report
            child.wait()
        finally:
            if child.poll() is None:  # interrupted here: the child stops its processes
                os.killpg(child.pid, signal.SIGINT)
                try:
                    child.wait(timeout=STOP_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    os.killpg(child.pid, signal.SIGKILL)
                    child.wait()
    if 'bag' in result:
        return Path(result['bag'])
    msg = result.get('error') or (f'{spec.name}: the run on {hosts.a.name} exited with '
                                  f'{child.returncode}:\n{log_path.read_text()[-2000:]}')
    raise PipelineError(msg)


def _json_object(line: str) -> dict[str, str]:
    """Return the JSON object on a line, or {} for any other line of the child's stdout."""
    try:
        value = json.loads(line)
    except ValueError:
        return {}
    return value if isinstance(value, dict) else {}


def _run_job(job_path: str) -> int:
    """Run the job file of :func:`run_across_hosts`; report on stdout as JSON lines."""
    job = json.loads(Path(job_path).read_text())
    placement = {exe: Placement(tuple(p['prefix']), p['env'])
                 for exe, p in job['placement'].items()}
    shown = [-1.0]

    def report(**entry: object) -> None:
        print(json.dumps(entry), flush=True)

    def progress(fraction: float) -> None:
        if fraction != shown[0]:
            shown[0] = fraction
            report(progress=fraction)

    try:
        bag = run_closed_loop(RunSpec(**job['spec']), Path(job['run_dir']), progress,
                              placement)
    except FlexlinkError as err:
        report(error=str(err))
        return 1
    report(bag=str(bag))
    return 0


if __name__ == '__main__':
    sys.exit(_run_job(sys.argv[1]))
