"""shaper_node and sim_node built in the test's own process and Context, as rclpy's tests do.

The nodes take rclpy Node's keyword arguments (``context``, ``parameter_overrides``, ...), so a
test needs no subprocess and no executable: the node under test spins in a thread of the test's
process, the test's own publisher, subscriber and parameter client in the test's executor
(tests/in_process.py, conftest.py's ``start_in_process``).
"""

import math


def _accel(node: object, value_mps2: float) -> object:
    from geometry_msgs.msg import AccelStamped

    msg = AccelStamped()
    msg.header.stamp = node.get_clock().now().to_msg()
    msg.accel.linear.x = value_mps2
    return msg


def test_shaper_node_in_process_shapes_and_keeps_its_config(start_in_process, ros_node) -> None:
    from flexlink_msgs.msg import ShaperStatus
    from flexlink_shaper.shaper_node import ShaperNode
    from geometry_msgs.msg import AccelStamped
    from rclpy.parameter import Parameter

    zv_hz = 2.0  # undamped ZV: impulses 1/2, 1/2 at 0 and half a period, 0.25 s [Hz]
    run = start_in_process(ShaperNode, namespace='/inproc', parameter_overrides=[
        Parameter('shaper_type', value='zv'), Parameter('frequencies_hz', value=[zv_hz]),
        Parameter('damping_ratios', value=[0.0])])
    shaped: list[float] = []
    status: list[ShaperStatus] = []
    pub = ros_node.node.create_publisher(AccelStamped, '/inproc/cmd_accel_raw', 10)
    ros_node.node.create_subscription(AccelStamped, '/inproc/cmd_accel',
                                      lambda m: shaped.append(m.accel.linear.x), 100)
    ros_node.node.create_subscription(ShaperStatus, '/inproc/shaper_status', status.append, 10)
    assert run.spin_until(lambda: pub.get_subscription_count() >= 1 and bool(status))
    assert list(status[-1].amplitudes) == [0.5, 0.5]
    assert math.isclose(status[-1].duration, 0.5 / zv_hz, rel_tol=1e-12)

    # A step of 1 m/s^2: the output is 1/2 for the first half period, then 1.
    step_mps2 = 1.0
    assert run.spin_until(lambda: len(shaped) > 0 and shaped[-1] == step_mps2,
                          every=lambda: pub.publish(_accel(ros_node.node, step_mps2)))
    assert all(math.isfinite(v) for v in shaped)
    assert shaped[0] == 0.5 * step_mps2
    # The delayed copy of a constant input is 0 before its start and 1 after: no level between.
    assert set(shaped) == {0.5 * step_mps2, step_mps2}
    assert shaped == sorted(shaped)  # 1/2 then 1, never back

    # A refused change leaves the node as it was.
    result = ros_node.set_remote('/inproc/shaper_node',
                                 [Parameter('frequencies_hz', value=[-1.0])])[0]
    assert result.successful is False
    assert 'frequencies_hz' in result.reason
    assert ros_node.get_remote('/inproc/shaper_node', ['frequencies_hz']) == [[zv_hz]]


def test_sim_node_in_process_follows_the_command(start_in_process, ros_node) -> None:
    from flexlink_msgs.msg import LinkState
    from flexlink_sim.sim_node import SimNode
    from geometry_msgs.msg import AccelStamped
    from rclpy.parameter import Parameter

    run = start_in_process(SimNode, namespace='/inproc', parameter_overrides=[
        Parameter('publish_rate_hz', value=100.0), Parameter('command_timeout_s', value=1.0),
        Parameter('kappa', value=0.1)])
    states: list[LinkState] = []
    pub = ros_node.node.create_publisher(AccelStamped, '/inproc/cmd_accel', 10)
    ros_node.node.create_subscription(LinkState, '/inproc/link_state', states.append, 100)
    assert run.spin_until(lambda: pub.get_subscription_count() >= 1 and bool(states))
    accel_mps2 = 2.0
    assert run.spin_until(
        lambda: sum(s.base_acceleration == accel_mps2 for s in states) >= 20,
        every=lambda: pub.publish(_accel(ros_node.node, accel_mps2)))
    moving = [s for s in states if s.base_acceleration == accel_mps2]
    for s in states:
        values = [s.base_position, s.base_velocity, s.tip_deflection, s.tip_velocity,
                  *s.modal_coordinates, *s.natural_frequencies]
        assert all(math.isfinite(v) for v in values)
    assert moving[-1].base_velocity > moving[0].base_velocity > 0.0  # it accelerates
    assert moving[-1].stable and moving[-1].natural_frequencies[0] > 0.0

    result = ros_node.set_remote('/inproc/sim_node', [Parameter('kappa', value=5.0)])[0]
    assert result.successful is False
    assert ros_node.get_remote('/inproc/sim_node', ['kappa']) == [0.1]
