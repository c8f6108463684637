"""replay: publishes a bag's messages at their recorded timing, scaled by ``rate``, then exits.

The CDR bytes of the bag are published as they are (``publish(bytes)``), so a subscriber gets
exactly what the recorder received; header stamps stay as recorded. Message i goes out
``(t_i - t_0) / rate`` of wall time after the first one, where t are the recorded log (receive)
times. Publishing starts once every replayed topic has a subscriber, and /clock too with
``clock_rate_hz`` (or after ``wait_for_subscribers_s``), and the node exits when the last
message is acknowledged by the reliable readers (`flexlink_common.ros_executor.run_node`'s
hand-over, bounded). With
``clock_rate_hz`` it also publishes /clock (rosgraph_msgs/Clock, sim_node's QoS) at that rate
of wall time, reading the recorded time the replay has reached, t_0 + rate · (wall time since
the start): nodes with ``use_sim_time`` then run on the bag's time base, as with
``ros2 bag play --clock``.

The node is not spun: it serves no callbacks, and a plain loop sleeping to each instant keeps
the timing to the scheduler's wake-up precision (tens of µs), which a 1 kHz timer would not.
"""

import time

from flexlink_common.param_table import config_from
from flexlink_common.ros_executor import run_node, running
from flexlink_common.ros_logging import node_logger
from flexlink_common.ros_params import declare_table
from flexlink_common.ros_qos import CLOCK_QOS
from rclpy.logging import get_logger
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from flexlink_tools.bag_reader import read_raw
from flexlink_tools.errors import BagError
from flexlink_tools.replay_config import NS_PER_S, PARAMS, ReplayConfig, schedule_s, timeline
from flexlink_tools.ros_bag import message_class, replay_qos
from flexlink_tools.topic_names import in_namespace

QOS_DEPTH = 1000  # writer history: 0.5 s of 2 topics at 1 kHz waits for a slow reader
GRAPH_POLL_S = 0.05  # how often the subscriber counts are checked while waiting [s]


class Replay(Node):
    """Read the bag, create one publisher per topic, then :meth:`run`."""

    def __init__(self) -> None:
        super().__init__('replay')
        self._config = config_from(ReplayConfig, declare_table(self, PARAMS))  # invalid: no start
        self._bag = read_raw(self._config.bag, self._config.topic_names)
        if not self._bag.messages:
            msg = f'{self._config.bag}: no messages on {", ".join(self._bag.msgtypes)}'
            raise BagError(msg)
        self._pubs = {}
        for topic, msgtype in self._bag.msgtypes.items():
            try:
                msg_class = message_class(msgtype)
            except (ImportError, AttributeError):
                msg = f'{topic}: type {msgtype} is not installed here; cannot publish it'
                raise BagError(msg) from None
            self._pubs[topic] = self.create_publisher(
                msg_class, in_namespace(topic, self._config.target_namespace),
                replay_qos(self._bag.offered_qos[topic], QOS_DEPTH))
        self._clock_pub = (self.create_publisher(Clock, '/clock', CLOCK_QOS)
                           if self._config.clock_rate_hz > 0.0 else None)

    def run(self) -> None:
        """Wait for subscribers, publish every message on time (run_node then hands over)."""
        self._wait_for_subscribers()
        messages = self._bag.messages
        offsets_s = schedule_s([m.log_time_ns for m in messages], self._config.rate)
        names = ', '.join(p.topic_name for p in self._pubs.values())
        node_logger(self).info(f'replaying {len(messages)} messages on {names} over '
                               f'{offsets_s[-1]:.3f} s (rate {self._config.rate})')
        t0_ns, tick = messages[0].log_time_ns, Clock()
        start_s = time.monotonic()
        for offset_s, index in timeline(offsets_s, self._config.clock_rate_hz):
            delay_s = start_s + offset_s - time.monotonic()
            if delay_s > 0.0:
                time.sleep(delay_s)
            if not running(self.context):
                return
            if index >= 0:
                message = messages[index]
                self._pubs[message.topic].publish(message.data)
            elif self._clock_pub is not None:
                now_ns = t0_ns + round(offset_s * self._config.rate * NS_PER_S)
                tick.clock.sec, tick.clock.nanosec = divmod(now_ns, NS_PER_S)
                self._clock_pub.publish(tick)
        late_s = time.monotonic() - start_s - offsets_s[-1]
        get_logger('replay').info(f'done: {len(messages)} messages, last one {late_s * 1e3:.2f} '
                                  'ms late')

    def _wait_for_subscribers(self) -> None:
        deadline_s = time.monotonic() + self._config.wait_for_subscribers_s
        waiting = list(self._pubs.values())
        if self._clock_pub is not None:  # a use_sim_time node would miss the first ticks
            waiting.append(self._clock_pub)
        while waiting and time.monotonic() < deadline_s and running(self.context):
            waiting = [p for p in waiting if p.get_subscription_count() == 0]
            if waiting:
                time.sleep(GRAPH_POLL_S)  # the graph updates in the background: just poll it
        if waiting:
            node_logger(self).warning(
                f'no subscriber after {self._config.wait_for_subscribers_s} s on '
                f'{", ".join(p.topic_name for p in waiting)}; replaying anyway')


def main(args: list[str] | None = None) -> None:
    """Replay the bag once and exit (exit 1 on bad parameters or a bad bag)."""
    run_node(Replay, 'replay', args, run=Replay.run)
