"""sim_node's command types (command_type): cmd_vel and joint_trajectory, against the core.

The node is built in the test's own process and Context (conftest.py's ``start_in_process``).
"""

import math

from tests.test_sim_node import (
    COMMANDS,
    END_OFFSET_S,
    NS_PER_S,
    TIMEOUT_S,
    _assert_matches_the_core,
    _stamp_ns,
    start_sim,
)

MATCH_STATES = 100  # 0.2 s of simulated time at the default 500 Hz, 0.1 s of wall time
# The newest state read may be behind the physics by the test's reading backlog (100 states
# queued, and a loaded machine): the commands start this much later than it [s].
LEAD_S = 1.0


def _start(start_in_process, ros_node, command_type: str, msg_type, topic: str):
    from flexlink_msgs.msg import LinkState

    proc = start_sim(start_in_process, '-p', f'command_type:={command_type}')
    states: list = []
    ros_node.node.create_subscription(LinkState, 'link_state', states.append, 100)
    pub = ros_node.node.create_publisher(msg_type, topic, 10)
    assert ros_node.spin_until(lambda: pub.get_subscription_count() > 0 and bool(states),
                               TIMEOUT_S), proc.log()
    # The publisher has matched the node's reader; the reader may match the publisher a little
    # later and miss what comes before: let the simulation run on for MATCH_STATES states.
    seen = len(states)
    assert ros_node.spin_until(lambda: len(states) >= seen + MATCH_STATES, TIMEOUT_S), proc.log()
    return proc, pub, states


def _twist(stamp_ns: int, velocity_mps: float):
    from geometry_msgs.msg import TwistStamped

    msg = TwistStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, NS_PER_S)
    msg.twist.linear.x = velocity_mps
    return msg


def test_cmd_vel_is_differentiated_over_each_interval(start_in_process, ros_node) -> None:
    from geometry_msgs.msg import TwistStamped

    proc, pub, states = _start(start_in_process, ros_node, 'twist_stamped', TwistStamped,
                               'cmd_vel')
    start_s = _stamp_ns(states[-1]) / NS_PER_S + LEAD_S
    stamps_ns = [round((start_s + offset_s) * NS_PER_S) for offset_s, _ in COMMANDS]
    # the velocities that COMMANDS' accelerations reach at the next stamp
    velocities = [0.0]
    for k in range(1, len(COMMANDS)):
        velocities.append(velocities[-1] + COMMANDS[k - 1][1]
                          * (stamps_ns[k] - stamps_ns[k - 1]) / NS_PER_S)
    # bad ones first: they must leave no trace
    pub.publish(_twist(stamps_ns[0], math.nan))
    pub.publish(_twist(stamps_ns[0], 0.0))
    pub.publish(_twist(stamps_ns[0], 1.0))  # not after the previous stamp
    for stamp_ns, velocity in zip(stamps_ns[1:], velocities[1:], strict=True):
        pub.publish(_twist(stamp_ns, velocity))
    # the node's finite differences, held over each interval, zero after the last
    commands = [(stamps_ns[k - 1] / NS_PER_S, (velocities[k] - velocities[k - 1])
                 / ((stamps_ns[k] - stamps_ns[k - 1]) / NS_PER_S))
                for k in range(1, len(stamps_ns))] + [(stamps_ns[-1] / NS_PER_S, 0.0)]
    _assert_matches_the_core(proc, ros_node, states, commands, start_s + END_OFFSET_S)
    assert ros_node.spin_until(lambda: 'twist.linear.x = nan' in proc.log()
                               and 'dropped command' in proc.log(), TIMEOUT_S), proc.log()
    assert proc.running()
    assert math.isclose(states[-1].base_velocity, velocities[-1], rel_tol=1e-6)


def test_a_late_velocity_supersedes_from_the_newest_one_before_it(start_in_process,
                                                                  ros_node) -> None:
    """A shaper's provisional tail overtaken by a late input: the stream goes back in time."""
    from geometry_msgs.msg import TwistStamped

    proc, pub, states = _start(start_in_process, ros_node, 'twist_stamped', TwistStamped,
                               'cmd_vel')
    start_s = _stamp_ns(states[-1]) / NS_PER_S + LEAD_S
    at_ns = [round((start_s + offset_s) * NS_PER_S) for offset_s in (0.0, 0.3, 0.6, 0.9, 1.2)]
    for stamp_ns, velocity in zip(at_ns, (0.0, 0.6, 1.2, 1.2, 1.2), strict=True):
        pub.publish(_twist(stamp_ns, velocity))  # the tail: 1.2 m/s held from 0.6 s
    # the late input, stamped 0.45 s, supersedes everything from 0.3 s on; then the stream goes on
    late_ns = round((start_s + 0.45) * NS_PER_S)
    pub.publish(_twist(late_ns, 0.9))
    end_ns = round((start_s + 0.8) * NS_PER_S)
    pub.publish(_twist(end_ns, 0.9))
    commands = [(at_ns[0] / NS_PER_S, 0.6 / 0.3), (at_ns[1] / NS_PER_S, 0.3 / 0.15),
                (late_ns / NS_PER_S, 0.0), (end_ns / NS_PER_S, 0.0)]
    _assert_matches_the_core(proc, ros_node, states, commands, start_s + END_OFFSET_S)
    assert math.isclose(states[-1].base_velocity, 0.9, rel_tol=1e-6)
    assert proc.running()


def _trajectory(stamp_ns: int, points: list[tuple[float, float]],
                joints=('lift', 'fork_axis'), n_accels: int = 2):
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, NS_PER_S)
    msg.joint_names = list(joints)
    for at_s, accel in points:
        point = JointTrajectoryPoint()
        point.time_from_start.sec, point.time_from_start.nanosec = divmod(
            round(at_s * NS_PER_S), NS_PER_S)
        point.accelerations = [0.5, accel][:n_accels]
        msg.points.append(point)
    return msg


def test_joint_trajectory_accelerations_of_the_axis_joint(start_in_process, ros_node) -> None:
    from trajectory_msgs.msg import JointTrajectory

    proc, pub, states = _start(start_in_process, ros_node, 'joint_trajectory', JointTrajectory,
                               'joint_trajectory')
    start_s = _stamp_ns(states[-1]) / NS_PER_S + LEAD_S
    first_s = COMMANDS[0][0]
    base_ns = round((start_s + first_s) * NS_PER_S)
    points = [(offset_s - first_s, accel) for offset_s, accel in COMMANDS]
    # refused whole: no axis joint, a point without its acceleration, a non-finite one
    pub.publish(_trajectory(base_ns, points, joints=('lift', 'elbow')))
    pub.publish(_trajectory(base_ns, points, n_accels=1))
    pub.publish(_trajectory(base_ns, [(0.0, 1.0), (0.1, math.inf)]))
    pub.publish(_trajectory(base_ns, points))
    commands = [(base_ns / NS_PER_S + at_s, accel) for at_s, accel in points]
    _assert_matches_the_core(proc, ros_node, states, commands, start_s + END_OFFSET_S)
    assert ros_node.spin_until(lambda: "lacks axis_joint 'fork_axis'" in proc.log(),
                               TIMEOUT_S), proc.log()
    assert proc.running()


def test_a_huge_or_broken_serialized_trajectory_is_dropped_before_it_is_built(
        start_in_process, ros_node) -> None:
    """Bytes claiming a million points, or no JointTrajectory at all: dropped, counted, on."""
    import struct

    from flexlink_common.cdr import MAX_TRAJECTORY_POINTS
    from rclpy.serialization import serialize_message
    from trajectory_msgs.msg import JointTrajectory

    proc, pub, states = _start(start_in_process, ros_node, 'joint_trajectory', JointTrajectory,
                               'joint_trajectory')
    start_s = _stamp_ns(states[-1]) / NS_PER_S + LEAD_S
    empty = serialize_message(_trajectory(0, []))  # the points count is its last field
    bad = [empty[:-4] + struct.pack('<I', 10**6), b'\x00\x01\x00\x00' + b'\xff' * 40,
           empty[:-4] + struct.pack('<I', 2) + b'\x01\x02\x03']  # the last: points cut short
    for k, data in enumerate(bad, start=1):
        pub.publish(data)
        assert ros_node.spin_until(lambda k=k: proc.node._dropped == k, TIMEOUT_S), proc.log()
    # the lines after the first fall within its warning's throttle
    assert (f'dropped command (1 so far): points must hold at most {MAX_TRAJECTORY_POINTS} '
            'waypoints, got 1000000 (refused before the message was built)') in proc.log()
    first_s = COMMANDS[0][0]
    base_ns = round((start_s + first_s) * NS_PER_S)
    points = [(offset_s - first_s, accel) for offset_s, accel in COMMANDS]
    pub.publish(_trajectory(base_ns, points))
    commands = [(base_ns / NS_PER_S + at_s, accel) for at_s, accel in points]
    _assert_matches_the_core(proc, ros_node, states, commands, start_s + END_OFFSET_S)
    assert proc.running()
