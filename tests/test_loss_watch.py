"""Lost-message totals are polled, and no node hands a message-lost event to an executor.

rmw_fastrtps 8.4 can deadlock a node whose executor serves a message-lost event callback
(flexlink_common.ros_loss has the two lock orders); the nodes read the totals through
``LossWatch`` instead, which never gives the event to an executor.
"""

import pytest
from rclpy.parameter import Parameter

TIMEOUT_S = 30.0  # wall time for discovery and delivery on a loaded machine [s]
NS = '/losswatch'


def _message_lost_handlers(node) -> list:
    from rclpy.event_handler import EventHandler, QoSSubscriptionEventType

    # pybind11 enums compare by value across types: RCL_PUBLISHER_INCOMPATIBLE_TYPE == 3 too
    return [w for w in node.waitables if isinstance(w, EventHandler)
            and isinstance(w.event_type, QoSSubscriptionEventType)
            and w.event_type == QoSSubscriptionEventType.RCL_SUBSCRIPTION_MESSAGE_LOST]


#: A publisher process: best-effort bursts of 2000 32 kB messages (fragments that overflow the
#: transport's buffers), 0.3 s apart, once it sees a subscriber; until SIGINT or 60 bursts.
SENDER = """
import sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)  # SIGINT: KeyboardInterrupt only
node = rclpy.create_node('loss_sender')
pub = node.create_publisher(String, sys.argv[1], QoSProfile(
    depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
deadline = time.monotonic() + 30.0
while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
    time.sleep(0.01)
big = String(data='x' * 32000)
try:
    for _ in range(60):
        for _ in range(2000):
            pub.publish(big)
        time.sleep(0.3)
except KeyboardInterrupt:  # the test's stop
    pass
node.destroy_node()
rclpy.try_shutdown()
"""


def test_a_watch_reports_the_growing_total_of_lost_messages(ros_node) -> None:
    """A publisher process's lossy best-effort bursts: each poll that finds more reports it.

    Another process, not another Context of this one: Fast DDS delivers between participants
    of one process intra-process, which loses nothing it could report.
    """
    import signal
    import subprocess
    import sys

    from flexlink_common.ros_loss import LossWatch
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    topic = f'{NS}/burst'
    totals: list[int] = []
    received: list = []
    watch = LossWatch(ros_node.node)
    sub = ros_node.node.create_subscription(String, topic, received.append, QoSProfile(
        depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    assert watch.watch(sub, totals.append)
    assert watch.watched_topics == [topic]
    assert not _message_lost_handlers(ros_node.node)  # no executor serves the event
    sender = subprocess.Popen([sys.executable, '-c', SENDER, topic])
    try:
        assert ros_node.spin_until(lambda: bool(totals) or sender.poll() is not None,
                                   2 * TIMEOUT_S)
        assert totals, f'received {len(received)}, no loss reported; sender {sender.poll()}'
        ros_node.spin_until(lambda: len(totals) > 1 or sender.poll() is not None, TIMEOUT_S)
        watch.poll()
        print(f'received {len(received)}, reported lost totals {totals}')
        assert totals == sorted(set(totals))  # each call a total that grew
    finally:
        sender.send_signal(signal.SIGINT)  # a clean exit: its shared memory is freed
        try:
            sender.wait(TIMEOUT_S)
        except subprocess.TimeoutExpired:
            sender.kill()
            sender.wait()
        watch.destroy()


def _shaper(context):
    from flexlink_shaper.shaper_node import ShaperNode
    return ShaperNode(context=context, namespace=NS), ['/losswatch/cmd_accel_raw']


def _sim(context):
    from flexlink_sim.sim_node import SimNode
    return SimNode(context=context, namespace=NS), ['/losswatch/cmd_accel',
                                                    '/losswatch/base_force']


def _identifier(context):
    from flexlink_tools.identifier_node import IdentifierNode
    return (IdentifierNode(context=context, namespace=NS),
            ['/losswatch/link_state', '/losswatch/cmd_accel'])


@pytest.mark.parametrize('build', [_shaper, _sim, _identifier])
def test_every_input_is_watched_and_no_executor_serves_its_loss(ros_node, build) -> None:
    node, inputs = build(ros_node.node.context)
    try:
        assert node._loss.watched_topics == inputs
        assert not _message_lost_handlers(node)
    finally:
        node.destroy_node()


def test_the_recorder_watches_each_topic_it_subscribes(tmp_path, ros_node) -> None:
    from flexlink_msgs.msg import LinkState
    from flexlink_tools.recorder_node import Recorder

    recorder = Recorder(context=ros_node.node.context, namespace=NS, parameter_overrides=[
        Parameter('output_dir', value=str(tmp_path / 'bag')),
        Parameter('topics', value='link_state')])
    ros_node.executor.add_node(recorder)
    try:
        pub = ros_node.node.create_publisher(LinkState, f'{NS}/link_state', 10)
        assert ros_node.spin_until(lambda: pub.get_subscription_count() > 0, TIMEOUT_S)
        assert recorder._loss.watched_topics == [f'{NS}/link_state']
        assert not _message_lost_handlers(recorder)
    finally:
        ros_node.executor.remove_node(recorder)
        recorder.destroy_node()
