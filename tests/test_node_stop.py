"""A node stopped by SIGINT hands over what it has published before it exits.

A reliable writer that exits takes with it what a reader has not acknowledged yet: a reader
that lags (here: stopped with SIGSTOP, as a starved process is) would lose the writer's last
messages, with no loss reported. The flexlink executables stop on SIGINT or SIGTERM by
leaving their spin loop with the context still valid, and wait (bounded) until every reliable
reader has acknowledged what they published (``flexlink_common.ros_executor.run_node``).

The wait is bounded (``HANDOVER_TIMEOUT_S``) and goes at the middleware's pace: what overflowed
the stopped reader's shared-memory port is sent again only after the writer's next heartbeat,
and on a loaded machine that can take longer than the bound. The promise is therefore: every
answer reaches the reader, or the node says that a reader was left behind; and in either case
the reader gets what the node had already delivered to it (without the hand-over: nothing).
"""

import os
import select
import signal
import subprocess
import sys
import time

import pytest

DISCOVERY_TIMEOUT_S = 30.0  # [s]
N_INPUTS = 1000  # more than the middleware's shared-memory port holds for a stopped reader
INPUT_SPACING_NS = 100_000  # 0.1 ms between stamps [ns]
READER_STOPPED_S = 0.5  # how long the reader stays stopped after the SIGINT [s]
SIGNAL_AGAIN_S = 0.02  # period of the further stop signals until the node has exited [s]
READER_TIMEOUT_S = 60.0  # the reader's own bound for the whole stream [s]
LEFT_BEHIND = 'a reliable reader had not acknowledged everything'  # the node's warning

# Subscribes cmd_accel (reliable, deep enough for the whole stream); says "ready" once a
# first message has come (the node's writer has matched it), reads the first stamp of the
# stream from stdin, and exits once every expected stamp has come or its deadline passed,
# printing how many came.
READER = r"""
import sys, time
import rclpy
from geometry_msgs.msg import AccelStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

n, spacing_ns, timeout_s = (int(a) for a in sys.argv[1:4])
got = set()
rclpy.init()
node = rclpy.create_node('lagging_reader')
node.create_subscription(
    AccelStamped, 'cmd_accel',
    lambda m: got.add(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
    QoSProfile(depth=4 * n, reliability=ReliabilityPolicy.RELIABLE))
executor = SingleThreadedExecutor()
executor.add_node(node)
deadline = time.monotonic() + timeout_s
while not got and time.monotonic() < deadline:
    executor.spin_once(timeout_sec=0.05)
print('ready', flush=True)
base_ns = int(sys.stdin.readline())
expected = {base_ns + k * spacing_ns for k in range(n)}
while not expected <= got and time.monotonic() < deadline:
    executor.spin_once(timeout_sec=0.05)
print(len(expected & got), flush=True)
"""


@pytest.mark.parametrize('stop_signal', [signal.SIGINT, signal.SIGTERM],
                         ids=['SIGINT', 'SIGTERM'])
def test_a_stopped_reader_gets_every_answer_sent_before_the_stop(stop_signal, start_executable,
                                                                 ros_node) -> None:
    from geometry_msgs.msg import AccelStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    node = ros_node.node
    reader = subprocess.Popen(
        [sys.executable, '-c', READER, str(N_INPUTS), str(INPUT_SPACING_NS),
         str(int(READER_TIMEOUT_S))], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        # every input answered however late the node takes it (no stamp tolerance)
        shaper = start_executable('flexlink_shaper', 'shaper_node', '-p',
                                  f'qos_depth:={2 * N_INPUTS}', '-p', 'stamp_tolerance_s:=0.0')
        qos = QoSProfile(depth=2 * N_INPUTS, reliability=ReliabilityPolicy.RELIABLE)
        answered: set[int] = set()
        node.create_subscription(
            AccelStamped, 'cmd_accel',
            lambda m: answered.add(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec), qos)
        pub = node.create_publisher(AccelStamped, 'cmd_accel_raw', qos)
        msg = AccelStamped()
        assert reader.stdout is not None

        def reader_ready() -> bool:
            # Warm-up inputs until the reader has had an answer: the node's writer matched it.
            msg.header.stamp = node.get_clock().now().to_msg()
            pub.publish(msg)
            return bool(select.select([reader.stdout], [], [], 0.05)[0])

        assert ros_node.spin_until(reader_ready, DISCOVERY_TIMEOUT_S), shaper.log()
        assert reader.stdout.readline().strip() == 'ready'
        base_ns = node.get_clock().now().nanoseconds + 50_000_000  # 50 ms ahead of the clock
        assert reader.stdin is not None
        reader.stdin.write(f'{base_ns}\n')
        reader.stdin.flush()
        os.kill(reader.pid, signal.SIGSTOP)
        stamps = [base_ns + k * INPUT_SPACING_NS for k in range(N_INPUTS)]
        for k, stamp in enumerate(stamps):
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
            msg.accel.linear.x = 0.01 * (k % 100)  # [m/s^2]
            pub.publish(msg)
        assert ros_node.spin_until(lambda: answered.issuperset(stamps), DISCOVERY_TIMEOUT_S), \
            (len(answered), shaper.log())
        shaper.signal(stop_signal)
        time.sleep(READER_STOPPED_S)  # the scenario: the reader lags this long
        os.kill(reader.pid, signal.SIGCONT)
        out, _ = reader.communicate(timeout=READER_TIMEOUT_S + 30.0)
        # More stop signals until it has exited (a second Ctrl-C, launch's SIGTERM): during
        # the hand-over and the teardown they only ask again, and the exit stays clean.
        deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
        while shaper.running() and time.monotonic() < deadline:
            shaper.signal(stop_signal)
            ros_node.spin_until(lambda: not shaper.running(), SIGNAL_AGAIN_S)
        assert shaper.stop() == 0, shaper.log()
        got, log = int(out.strip()), shaper.log()
        assert got == N_INPUTS or (0 < got and LEFT_BEHIND in log), (got, log)
    finally:
        if reader.poll() is None:
            os.kill(reader.pid, signal.SIGCONT)
            reader.kill()
            reader.wait()


def test_a_node_prints_every_threads_stack_on_sigusr1_and_keeps_running(start_executable,
                                                                        ros_node) -> None:
    """``kill -USR1`` on a node: its threads' Python stacks go to stderr, it goes on serving."""
    from flexlink_common.process_signals import STACKS_SIGNAL

    shaper = start_executable('flexlink_shaper', 'shaper_node', '-r', '__ns:=/stacks')
    assert ros_node.spin_until(lambda: ros_node.node.count_publishers('/stacks/cmd_accel') > 0,
                               DISCOVERY_TIMEOUT_S), shaper.log()
    os.kill(shaper.popen.pid, STACKS_SIGNAL)
    assert ros_node.spin_until(lambda: 'ros_executor.py' in shaper.log(), 10.0), shaper.log()
    assert 'Current thread' in shaper.log() and '(most recent call first)' in shaper.log()
    assert shaper.running()
    assert shaper.stop() == 0


def test_a_stop_that_times_out_leaves_the_nodes_stacks_in_its_log(start_executable,
                                                                  ros_node) -> None:
    """RosProcess.stop past its timeout sends STACKS_SIGNAL before the SIGKILL.

    A timeout of 0 s runs out while the node is still leaving its spin loop: the stacks it
    prints then are those of its stop.
    """
    shaper = start_executable('flexlink_shaper', 'shaper_node', '-r', '__ns:=/stuck')
    assert ros_node.spin_until(lambda: ros_node.node.count_publishers('/stuck/cmd_accel') > 0,
                               DISCOVERY_TIMEOUT_S), shaper.log()
    status = shaper.stop(timeout_s=0.0)
    assert '(most recent call first)' in shaper.log(), (status, shaper.log())
    assert status in (0, -signal.SIGKILL)
