"""shaper_node and sim_node built in the test's own process and Context, as rclpy's tests do.

The nodes take rclpy Node's keyword arguments (``context``, ``parameter_overrides``, ...), so a
test needs no subprocess, no executable and no wall-clock pacing across processes: one
executor spins the node under test and the test's own publisher and subscriber.
"""

import math
import time

TIMEOUT_S = 20.0  # wall time allowed for discovery and for the outputs to arrive [s]
COMMAND_PERIOD_S = 0.01  # the test's command rate, 100 Hz [s]


class InProcess:
    """One executor spinning a node under test and the test's own node, in ``ctx``."""

    def __init__(self, ctx: object, node: object) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.node = node
        self.peer = rclpy.create_node('in_process_peer', context=ctx)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(node)
        self.executor.add_node(self.peer)

    def spin_until(self, condition, timeout_s: float = TIMEOUT_S, every=None) -> bool:
        """Spin until ``condition()``; call ``every()`` at COMMAND_PERIOD_S meanwhile."""
        deadline = time.monotonic() + timeout_s
        next_s = time.monotonic()
        while not condition():
            now = time.monotonic()
            if now >= deadline:
                return False
            if every is not None and now >= next_s:
                every()
                next_s = now + COMMAND_PERIOD_S
            self.executor.spin_once(timeout_sec=min(COMMAND_PERIOD_S, deadline - now))
        return True

    def close(self) -> None:
        self.executor.shutdown()
        self.peer.destroy_node()
        self.node.destroy_node()


def _accel(node: object, value_mps2: float) -> object:
    from geometry_msgs.msg import AccelStamped

    msg = AccelStamped()
    msg.header.stamp = node.get_clock().now().to_msg()
    msg.accel.linear.x = value_mps2
    return msg


def test_shaper_node_in_process_shapes_and_keeps_its_config(ros_context) -> None:
    from flexlink_msgs.msg import ShaperStatus
    from flexlink_shaper.shaper_node import ShaperNode
    from geometry_msgs.msg import AccelStamped
    from rclpy.parameter import Parameter

    zv_hz = 2.0  # undamped ZV: impulses 1/2, 1/2 at 0 and half a period, 0.25 s [Hz]
    node = ShaperNode(context=ros_context, namespace='/inproc', parameter_overrides=[
        Parameter('shaper_type', value='zv'), Parameter('frequencies_hz', value=[zv_hz]),
        Parameter('damping_ratios', value=[0.0])])
    run = InProcess(ros_context, node)
    try:
        shaped: list[float] = []
        status: list[ShaperStatus] = []
        pub = run.peer.create_publisher(AccelStamped, '/inproc/cmd_accel_raw', 10)
        run.peer.create_subscription(AccelStamped, '/inproc/cmd_accel',
                                     lambda m: shaped.append(m.accel.linear.x), 100)
        run.peer.create_subscription(ShaperStatus, '/inproc/shaper_status', status.append, 10)
        assert run.spin_until(lambda: pub.get_subscription_count() >= 1 and bool(status))
        assert list(status[-1].amplitudes) == [0.5, 0.5]
        assert math.isclose(status[-1].duration, 0.5 / zv_hz, rel_tol=1e-12)

        # A step of 1 m/s^2: the output is 1/2 for the first half period, then 1.
        step_mps2 = 1.0
        assert run.spin_until(lambda: len(shaped) > 0 and shaped[-1] == step_mps2,
                              every=lambda: pub.publish(_accel(run.peer, step_mps2)))
        assert all(math.isfinite(v) for v in shaped)
        assert shaped[0] == 0.5 * step_mps2
        # The delayed copy of a constant input is 0 before its start and 1 after: no level between.
        assert set(shaped) == {0.5 * step_mps2, step_mps2}
        assert shaped == sorted(shaped)  # 1/2 then 1, never back

        # A refused change leaves the node as it was.
        result = node.set_parameters([Parameter('frequencies_hz', value=[-1.0])])[0]
        assert result.successful is False
        assert 'frequencies_hz' in result.reason
        assert list(node.get_parameter('frequencies_hz').value) == [zv_hz]
    finally:
        run.close()


def test_sim_node_in_process_follows_the_command(ros_context) -> None:
    from flexlink_msgs.msg import LinkState
    from flexlink_sim.sim_node import SimNode
    from geometry_msgs.msg import AccelStamped
    from rclpy.parameter import Parameter

    node = SimNode(context=ros_context, namespace='/inproc', parameter_overrides=[
        Parameter('publish_rate_hz', value=100.0), Parameter('command_timeout_s', value=1.0),
        Parameter('kappa', value=0.1)])
    run = InProcess(ros_context, node)
    try:
        states: list[LinkState] = []
        pub = run.peer.create_publisher(AccelStamped, '/inproc/cmd_accel', 10)
        run.peer.create_subscription(LinkState, '/inproc/link_state', states.append, 100)
        assert run.spin_until(lambda: pub.get_subscription_count() >= 1 and bool(states))
        accel_mps2 = 2.0
        assert run.spin_until(
            lambda: sum(s.base_acceleration == accel_mps2 for s in states) >= 20,
            every=lambda: pub.publish(_accel(run.peer, accel_mps2)))
        moving = [s for s in states if s.base_acceleration == accel_mps2]
        for s in states:
            values = [s.base_position, s.base_velocity, s.tip_deflection, s.tip_velocity,
                      *s.modal_coordinates, *s.natural_frequencies]
            assert all(math.isfinite(v) for v in values)
        assert moving[-1].base_velocity > moving[0].base_velocity > 0.0  # it accelerates
        assert moving[-1].stable and moving[-1].natural_frequencies[0] > 0.0

        result = node.set_parameters([Parameter('kappa', value=5.0)])[0]
        assert result.successful is False
        assert node.get_parameter('kappa').value == 0.1
    finally:
        run.close()
