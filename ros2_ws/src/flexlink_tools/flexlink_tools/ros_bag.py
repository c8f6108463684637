"""ROS side of the bag tools: message classes by type name, and QoS to and from a bag."""

import importlib
from collections.abc import Mapping, Sequence
from typing import Any

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from flexlink_tools.bag_writer import qos_dict

INFINITE_NS = 2**63 - 1  # rclpy's Infinite duration [ns]


def message_class(msgtype: str) -> type:
    """Return the Python class of ``pkg/msg/Name`` (what ``create_subscription`` needs).

    Raises
    ------
    ImportError, AttributeError
        If the package's Python messages are not installed or lack the type.
    """
    package, _, name = msgtype.split('/')
    cls: type = getattr(importlib.import_module(f'{package}.msg'), name)
    return cls


def offered_qos(profile: QoSProfile) -> dict[str, Any]:
    """Return a publisher's QoS in rosbag2 v9 form, as ``ros2 bag record`` stores it."""
    def ns(duration: Any) -> int | None:
        return None if duration.nanoseconds >= INFINITE_NS else duration.nanoseconds

    return qos_dict(
        history=HistoryPolicy(profile.history).name.lower(), depth=profile.depth,
        reliability=ReliabilityPolicy(profile.reliability).name.lower(),
        durability=DurabilityPolicy(profile.durability).name.lower(),
        liveliness=LivelinessPolicy(profile.liveliness).name.lower(),
        deadline_ns=ns(profile.deadline), lifespan_ns=ns(profile.lifespan),
        liveliness_lease_duration_ns=ns(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


def subscription_qos(profiles: Sequence[QoSProfile], depth: int) -> QoSProfile:
    """Reader QoS that matches every publisher and loses nothing a reliable one resends.

    Reliable only if all publishers are (a reliable reader does not match a best-effort
    writer); transient-local only if all are (to get latched messages such as /tf_static).
    """
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def replay_qos(offered: Sequence[Mapping[str, Any]], depth: int) -> QoSProfile:
    """Writer QoS for replaying a recorded topic.

    Always reliable (a reliable writer serves reliable and best-effort readers alike, see
    flexlink_common.ros_qos); transient-local if the recorded publishers were.
    """
    latched = bool(offered) and all(q.get('durability') == 'transient_local' for q in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
