"""A node under test built in the test's own process and Context (the harness of the node tests).

The flexlink nodes take rclpy Node's keyword arguments (``context``, ``namespace``,
``parameter_overrides``, ``cli_args``, ...). :class:`NodeUnderTest` builds one in the Context
of the test's peer node (conftest.py's ``ros_node``) and spins it, in a thread of the test's
process, with the executor its ``executor`` parameter names (as the executable's main() does),
while the test spins the peer's: the peer's publishers, subscriptions and parameter clients
talk to the node through the middleware exactly as they would to another process, with no
process to start and no imports to repeat. conftest.py's ``start_in_process`` fixture builds
them and destroys them after the test, also when it fails.

Not one executor for both: rclpy 7.1.6's SingleThreadedExecutor spinning shaper_node and the
peer together was seen leaving a stream's inputs in the node's queue long enough for the node
to publish its tail mid-stream (docs/design/node_tests.md).

``ros_args`` are the arguments an executable takes after ``--ros-args`` (``-p name:=value``,
``--params-file FILE``, ``-r __ns:=/arm``): rcl parses them for this node alone, as it parses
the command line of the executable.

What only a separate process shows (its exit status, its default executor, its stdout) is for
the tests that start the installed executables (``start_executable``). The node's log lines
are read here from ``/rosout``, where rclpy publishes every line a node logs.
"""

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

TIMEOUT_S = 30.0  # wall time allowed for an answer of the node [s]
SPIN_POLL_S = 0.05  # wake-up period of the node's spin loop, to notice close() [s]
ROSOUT_DEPTH = 1000  # log lines kept for a late reader, as rcl's /rosout publisher does [-]
LEVELS = {10: 'DEBUG', 20: 'INFO', 30: 'WARN', 40: 'ERROR', 50: 'FATAL'}  # rcl_interfaces Log


class NodeUnderTest:
    """``node_class`` built in ``peer``'s Context and spun by ``peer``'s executor.

    Parameters
    ----------
    peer : conftest.RosTestNode
        The test's node and executor.
    node_class : type
        A flexlink node class; it is given ``context``, ``cli_args`` and ``node_kwargs``.
    ros_args : sequence of str
        Arguments after ``--ros-args``, as the executable would be given.
    node_kwargs
        Further rclpy Node keyword arguments (``namespace``, ``parameter_overrides``, ...).
    """

    def __init__(self, peer: Any, node_class: type, ros_args: Sequence[str] = (),
                 **node_kwargs: Any) -> None:
        from rcl_interfaces.msg import Log
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        self.peer = peer
        self._lines: list[str] = []
        self._logger = ''
        self._rosout = peer.node.create_subscription(
            Log, '/rosout', self._on_log,
            QoSProfile(depth=ROSOUT_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        cli_args = ['--ros-args', *ros_args] if ros_args else None
        try:
            self.node = node_class(context=peer.node.context, cli_args=cli_args, **node_kwargs)
        except BaseException:
            peer.node.destroy_subscription(self._rosout)
            raise
        self._logger = self.node.get_logger().name
        self._closed = False
        self._client: Any = None  # the peer's parameter client of the node, once needed
        self._error: BaseException | None = None  # what a callback of the node raised
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=self._logger, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from flexlink_common.ros_executor import make_executor

        executor = make_executor(getattr(self.node, 'executor_name', 'single_threaded'),
                                 context=self.node.context)
        try:
            executor.add_node(self.node)
            while not self._stop.is_set() and self.node.context.ok():
                executor.spin_once(timeout_sec=SPIN_POLL_S)
        except BaseException as err:  # the test sees it in running() and close()
            self._error = err
        finally:
            executor.shutdown()

    def _on_log(self, msg: Any) -> None:
        if msg.name == self._logger or msg.name.startswith(self._logger + '.'):
            self._lines.append(f'[{LEVELS.get(msg.level, msg.level)}] [{msg.name}]: {msg.msg}')

    def log(self) -> str:
        """The node's log lines received so far on /rosout, one a line."""
        return '\n'.join(self._lines)

    def running(self) -> bool:
        """True if no callback of the node raised, and it answers on its parameter services."""
        if self._closed or self._error is not None or not self._thread.is_alive():
            return False
        if self._client is None:
            self._client = self.peer.parameter_client(self.node.get_fully_qualified_name())
        future = self._client.list_parameters(['use_sim_time'], 1)
        return self.peer.spin_until(future.done, TIMEOUT_S) \
            and 'use_sim_time' in future.result().result.names

    def spin_until(self, condition: Callable[[], bool], timeout_s: float = TIMEOUT_S,
                   every: Callable[[], None] | None = None, period_s: float = 0.01) -> bool:
        """Spin until ``condition()``; call ``every()`` each ``period_s`` meanwhile."""
        deadline = time.monotonic() + timeout_s
        next_s = time.monotonic()
        while not condition():
            now = time.monotonic()
            if now >= deadline:
                return False
            if every is not None and now >= next_s:
                every()
                next_s = now + period_s
            self.peer.executor.spin_once(timeout_sec=min(period_s, deadline - now))
        return True

    def close(self) -> BaseException | None:
        """Stop the node's spin and destroy it (once); return what a callback of it raised."""
        if not self._closed:
            self._closed = True
            self._stop.set()
            self._thread.join()
            self.node.destroy_node()
            self.peer.node.destroy_subscription(self._rosout)
        return self._error
