"""sim_node against the pure beam core: built in the test's process, or the installed executable.

Most tests build the node in the test's own process and Context (conftest.py's
``start_in_process``); the one of the exit status after live changes starts the executable.
"""

import math

import numpy as np
import pytest
from flexlink_sim.config import SimConfig, beam_model_from_config
from rclpy.parameter import Parameter

NS_PER_S = 1_000_000_000
TIMEOUT_S = 30.0
# Commands stamped ahead of the first state received: (offset [s], base acceleration [m/s^2]).
COMMANDS = [(0.3, 2.0), (0.6, 6.0), (1.0, -3.0), (1.3, 0.0)]
END_OFFSET_S = 1.7
# The tests queue commands up to 1.3 s ahead of the clock: more than the default 1 s
# stamp_tolerance_s allows a stream.
SIM_ARGS = ('-p', 'publish_clock:=true', '-p', 'real_time_factor:=2.0',
            '-p', 'command_timeout_s:=5.0', '-p', 'stamp_tolerance_s:=5.0')


def _accel_msg(stamp_s: float, accel_mps2: float):
    from geometry_msgs.msg import AccelStamped

    msg = AccelStamped()
    stamp_ns = round(stamp_s * NS_PER_S)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, NS_PER_S)
    msg.accel.linear.x = accel_mps2
    return msg


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec


def start_sim(start_in_process, *ros_args: str):
    """sim_node built in the test's process with SIM_ARGS, then ``ros_args``."""
    from flexlink_sim.sim_node import SimNode

    return start_in_process(SimNode, *SIM_ARGS, *ros_args)


def _attach(proc, ros_node):
    """The test's command publisher and state list, once the node reads the commands."""
    from flexlink_msgs.msg import LinkState
    from geometry_msgs.msg import AccelStamped

    states: list = []
    ros_node.node.create_subscription(LinkState, 'link_state', states.append, 100)
    pub = ros_node.node.create_publisher(AccelStamped, 'cmd_accel', 10)
    assert ros_node.spin_until(lambda: pub.get_subscription_count() > 0, TIMEOUT_S), proc.log()
    return proc, pub, states


@pytest.fixture
def sim(start_in_process, ros_node):
    """A sim_node (time source, 2x real time), a command publisher and its states."""
    return _attach(start_sim(start_in_process), ros_node)


@pytest.fixture
def sim_process(start_executable, ros_node):
    """As ``sim``, the installed executable."""
    return _attach(start_executable('flexlink_sim', 'sim_node', *SIM_ARGS), ros_node)


def test_tip_deflection_matches_the_core(sim, ros_node) -> None:
    proc, pub, states = sim
    assert ros_node.spin_until(lambda: bool(states), TIMEOUT_S), proc.log()
    start_s = _stamp_ns(states[-1]) / NS_PER_S
    commands = [(start_s + offset_s, accel) for offset_s, accel in COMMANDS]
    for stamp_s, accel in commands:
        pub.publish(_accel_msg(stamp_s, accel))
    _assert_matches_the_core(proc, ros_node, states, commands, start_s + END_OFFSET_S)


def test_batches_in_lockstep_at_50x_match_the_core(start_in_process, ros_node) -> None:
    """At 50x real time a tick takes dozens of steps: the batch path (BeamModel.simulate)."""
    from flexlink_msgs.msg import LinkState
    from geometry_msgs.msg import AccelStamped

    proc = start_sim(start_in_process, '-p', 'lockstep:=true',
                     '-p', 'real_time_factor:=50.0')  # overrides SIM_ARGS'
    states: list = []
    ros_node.node.create_subscription(LinkState, 'link_state', states.append, 10000)
    pub = ros_node.node.create_publisher(AccelStamped, 'cmd_accel', 10)
    assert ros_node.spin_until(lambda: pub.get_subscription_count() > 0, TIMEOUT_S), proc.log()
    assert not states  # lockstep: nothing is simulated before the first command
    # the physics starts input_delay_s (default) behind the first clock value, 1 s
    start_s = 1.0 - SimConfig().input_delay_s
    commands = [(start_s + 0.02 + offset_s, accel) for offset_s, accel in COMMANDS]
    for stamp_s, accel in commands:
        pub.publish(_accel_msg(stamp_s, accel))
    _assert_matches_the_core(proc, ros_node, states, commands, start_s + END_OFFSET_S)


def _assert_matches_the_core(proc, ros_node, states: list, commands: list,
                             end_s: float) -> None:
    """Every state received matches BeamModel.simulate of the commands, held from their stamps."""
    end_ns = end_s * NS_PER_S
    assert ros_node.spin_until(lambda: bool(states) and _stamp_ns(states[-1]) > end_ns,
                               TIMEOUT_S), proc.log()
    # Reference: a state before the first command is the static sag at rest.
    model = beam_model_from_config(SimConfig(publish_clock=True, command_timeout_s=5.0))
    first_cmd_ns = round(commands[0][0] * NS_PER_S)
    ref = [s for s in states if _stamp_ns(s) < first_cmd_ns][-1]
    assert ref.tip_deflection == pytest.approx(model.static_tip_deflection_m(0.0), rel=1e-9)
    dt_ns = round(NS_PER_S / SimConfig().publish_rate_hz)
    t0 = _stamp_ns(ref)
    later = [s for s in states if _stamp_ns(s) > t0]
    n_steps = (_stamp_ns(later[-1]) - t0) // dt_ns
    starts_ns = t0 + dt_ns * np.arange(n_steps)
    accels = np.zeros(n_steps)
    for stamp_s, accel in commands:  # zero-order hold from each stamp on
        accels[starts_ns >= round(stamp_s * NS_PER_S)] = accel
    result = model.simulate(accels, dt_ns / NS_PER_S, model.static_state(0.0))
    index = [(_stamp_ns(s) - t0) // dt_ns for s in later]
    got = np.array([s.tip_deflection for s in later])
    want = result.tip_deflection_m[index]
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    # The run really moved the tip: the commands changed the deflection by millimetres.
    assert np.ptp(got) > 1e-3
    assert all(s.stable for s in later)
    assert later[-1].natural_frequencies[0] == pytest.approx(
        model.natural_frequencies_hz(0.0)[0], rel=1e-12)


def test_bad_commands_are_dropped_and_the_node_keeps_running(sim, ros_node) -> None:
    proc, pub, states = sim
    assert ros_node.spin_until(lambda: bool(states), TIMEOUT_S), proc.log()
    start_s = _stamp_ns(states[-1]) / NS_PER_S
    for accel in (math.nan, math.inf, 1.0e6):
        pub.publish(_accel_msg(start_s + 0.1, accel))
    pub.publish(_accel_msg(start_s + 0.2, 1.5))
    assert ros_node.spin_until(
        lambda: bool(states) and states[-1].base_acceleration == 1.5, TIMEOUT_S), proc.log()
    assert all(math.isfinite(s.tip_deflection) for s in states)
    assert ros_node.spin_until(lambda: 'dropped command' in proc.log(), TIMEOUT_S), proc.log()
    assert proc.running()


def test_parameters_live_and_rejected(sim_process, ros_node) -> None:
    """Through the executable: after the live changes it exits 0 on SIGINT."""
    proc, _, states = sim_process
    assert ros_node.spin_until(lambda: bool(states), TIMEOUT_S), proc.log()
    base_hz = states[-1].natural_frequencies[0]
    # Out of the descriptor's range: rclpy refuses before any callback.
    bad = ros_node.set_remote('sim_node', [Parameter('length_m', value=-1.0)])
    assert bad[0].successful is False
    # In range but refused by the core (payload outside the fork), with the core's reason.
    bad = ros_node.set_remote('sim_node', [Parameter('payload_kg', value=5.0),
                                           Parameter('payload_start_m', value=5.0)],
                              atomically=True)
    assert bad[0].successful is False
    assert 'payload_start_m' in bad[0].reason
    assert ros_node.get_remote('sim_node', ['payload_kg']) == [0.0]
    # Read-only structure.
    assert ros_node.set_remote('sim_node', [Parameter('num_modes', value=4)])[0].successful \
        is False
    # A live change: a panel on the fork lowers its frequency.
    good = ros_node.set_remote('sim_node', [Parameter('payload_kg', value=2.0)])
    assert good[0].successful is True
    assert ros_node.spin_until(lambda: states[-1].natural_frequencies[0] < 0.95 * base_hz,
                               TIMEOUT_S), states[-1].natural_frequencies
    assert proc.stop() == 0, proc.log()


def test_model_change_that_would_buckle_the_held_command_is_refused(sim, ros_node) -> None:
    proc, pub, states = sim
    assert ros_node.spin_until(lambda: bool(states), TIMEOUT_S), proc.log()
    start_s = _stamp_ns(states[-1]) / NS_PER_S
    held = 8.0  # [m/s^2]
    pub.publish(_accel_msg(start_s + 0.1, held))
    assert ros_node.spin_until(lambda: states[-1].base_acceleration == held, TIMEOUT_S), \
        proc.log()
    # A 20 kg panel lowers the critical acceleration below the held command.
    heavy = SimConfig(payload_kg=20.0, publish_clock=True, command_timeout_s=5.0)
    assert beam_model_from_config(heavy).critical_accel_mps2 < held
    result = ros_node.set_remote('sim_node', [Parameter('payload_kg', value=20.0)])[0]
    assert result.successful is False
    assert 'critical acceleration' in result.reason
    assert ros_node.get_remote('sim_node', ['payload_kg']) == [0.0]
    assert all(s.stable for s in states)


def test_a_model_change_is_checked_against_the_queued_commands(start_in_process,
                                                               ros_node) -> None:
    from flexlink_msgs.msg import LinkState
    from geometry_msgs.msg import AccelStamped

    # queued far enough ahead (30 s of simulated time) that it is still queued at the change
    proc = start_sim(start_in_process, '-p', 'stamp_tolerance_s:=60.0')  # overrides SIM_ARGS'
    states: list = []
    ros_node.node.create_subscription(LinkState, 'link_state', states.append, 100)
    pub = ros_node.node.create_publisher(AccelStamped, 'cmd_accel', 10)
    assert ros_node.spin_until(lambda: pub.get_subscription_count() > 0 and bool(states),
                               TIMEOUT_S), proc.log()
    queued = 40.0  # [m/s^2], stable at kappa 0.1, beyond the critical one at kappa 0.3
    assert beam_model_from_config(SimConfig(kappa=0.3)).critical_accel_mps2 < queued
    pub.publish(_accel_msg(_stamp_ns(states[-1]) / NS_PER_S + 30.0, queued))
    result = ros_node.set_remote('sim_node', [Parameter('kappa', value=0.3)])[0]
    assert result.successful is False
    assert 'queued' in result.reason and 'critical acceleration' in result.reason
    assert ros_node.get_remote('sim_node', ['kappa']) == [0.1]
    # a harmless change goes through, and input_delay_s is live
    assert ros_node.set_remote('sim_node', [Parameter('input_delay_s', value=0.05)])[0] \
        .successful
    assert proc.running()
    assert all(s.stable for s in states)


def test_a_wall_time_stamp_into_simulated_time_is_dropped_with_both_times(sim,
                                                                         ros_node) -> None:
    import time

    proc, pub, states = sim
    assert ros_node.spin_until(lambda: bool(states), TIMEOUT_S), proc.log()
    pub.publish(_accel_msg(time.time(), 3.0))  # ros2 topic pub stamps 'now' with wall time
    assert ros_node.spin_until(lambda: 'stamp_tolerance_s' in proc.log(), TIMEOUT_S), \
        proc.log()
    line = next(x for x in proc.log().splitlines() if 'stamp_tolerance_s' in x)
    assert 'from the clock' in line and 'dropped command' in line
    sim_s = _stamp_ns(states[-1]) / NS_PER_S
    pub.publish(_accel_msg(sim_s + 0.1, 1.5))
    assert ros_node.spin_until(lambda: states[-1].base_acceleration == 1.5, TIMEOUT_S), \
        proc.log()
    assert all(s.base_acceleration != 3.0 for s in states)
    assert proc.running()
