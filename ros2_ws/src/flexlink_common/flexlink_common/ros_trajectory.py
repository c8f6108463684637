"""A trajectory taken serialized: refused before rclpy builds it if it is huge or broken (rclpy).

A node subscribes to trajectory_msgs/JointTrajectory with ``raw=True`` and the callback
`serialized_callback` makes, which hands the bytes to `read_trajectory`: it reads the point count
first (`flexlink_common.cdr.trajectory_points`), so that a message of more than
`flexlink_common.cdr.MAX_TRAJECTORY_POINTS` points costs nothing, and builds the message only then.
rclpy's typed subscription would build every point first, and drop bytes that are not a
JointTrajectory without a word.
"""

from collections.abc import Callable

from rclpy.serialization import deserialize_message
from trajectory_msgs.msg import JointTrajectory

from flexlink_common.cdr import MAX_TRAJECTORY_POINTS, trajectory_points


def read_trajectory(data: bytes) -> tuple[JointTrajectory | None, str]:
    """Return the trajectory serialized in ``data`` and '', or None and why it is refused.

    The reason is one line: more than `MAX_TRAJECTORY_POINTS` points, or bytes that are not a
    serialized JointTrajectory (its header or ``joint_names`` broken, or its points).
    """
    n_points = trajectory_points(data)
    if n_points is None:
        return None, (f'not a serialized JointTrajectory ({len(data)} bytes: its header or '
                      'joint_names is cut short or broken)')
    if n_points > MAX_TRAJECTORY_POINTS:
        return None, (f'points must hold at most {MAX_TRAJECTORY_POINTS} waypoints, got '
                      f'{n_points} (refused before the message was built)')
    try:
        msg: JointTrajectory = deserialize_message(data, JointTrajectory)
    except RuntimeError as err:  # rclpy's RMWError: the points are broken
        return None, f'not a serialized JointTrajectory ({len(data)} bytes): {err}'
    return msg, ''


def serialized_callback(take: Callable[[JointTrajectory], None],
                        refuse: Callable[[str], None]) -> Callable[[bytes], None]:
    """Return a raw subscription's callback: `take` each trajectory, `refuse` the reason else."""
    def on_serialized(data: bytes) -> None:
        msg, reason = read_trajectory(data)
        if msg is None:
            refuse(reason)
        else:
            take(msg)
    return on_serialized
