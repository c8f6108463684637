"""The QoS profiles of every flexlink topic, in one place.

Commands are reliable, keep-last: a lost acceleration command is a wrong motion. High-rate state
(link_state) is published reliable too, with a deeper queue, which deviates from the usual
sensor-data preset on purpose: a reliable writer serves both kinds of reader, so a recorder can
subscribe reliably (and lose nothing) while plots and Foxglove subscribe best effort
(``SUBSCRIBE_STATE_QOS``); a best-effort writer would leave the recorder no choice. Users change
any of them through the read-only ``qos_overrides.<topic>.*`` parameters that
``QoSOverridingOptions.with_default_policies()`` declares.
"""

from rclpy.qos import (
    HistoryPolicy,
    QoSPolicyKind,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.qos_overriding_options import QoSOverridingOptions

COMMAND_QOS_DEPTH = 100  # default queue depth of command topics: 0.1 s at 1 kHz [messages]


def command_qos(depth: int = COMMAND_QOS_DEPTH) -> QoSProfile:
    """Reliable keep-last profile for commands and status messages."""
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


STATE_QOS_DEPTH = 100  # queue of the high-rate state writer: 0.2 s at 500 Hz [messages]

#: Writer profile of high-rate state (link_state): reliable, keep-last.
STATE_QOS = QoSProfile(depth=STATE_QOS_DEPTH, history=HistoryPolicy.KEEP_LAST,
                       reliability=ReliabilityPolicy.RELIABLE)

#: Reader profile for live views of high-rate state, where a late sample is worth nothing.
SUBSCRIBE_STATE_QOS = qos_profile_sensor_data

#: /clock: rclpy's TimeSource subscribes best effort with depth 1; only the newest time counts.
CLOCK_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                       reliability=ReliabilityPolicy.BEST_EFFORT)


def overridable(depth: bool = True) -> QoSOverridingOptions:
    """Let users override history, depth and reliability of a topic through parameters.

    The standard read-only ``qos_overrides.<topic>.<publisher|subscription>.<policy>``
    parameters (set at start-up); ``depth=False`` leaves the depth out, for a node whose
    depth is a live parameter of its own.
    """
    if depth:
        return QoSOverridingOptions.with_default_policies()
    return QoSOverridingOptions([QoSPolicyKind.HISTORY, QoSPolicyKind.RELIABILITY])
