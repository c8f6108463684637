"""A flexlink node run in a thread of this process, the way its executable runs it in its own.

Several nodes in one process, as rclcpp's component containers hold them: each
:class:`NodeThread` has its own rclpy Context (its own DDS participant, as a process has),
builds its node in its thread, serves it with :func:`flexlink_common.ros_executor.serve` (the
same spin or ``run``, and the same hand-over, as :func:`~flexlink_common.ros_executor.run_node`
gives the executable), destroys it and shuts its Context down. What crosses the middleware
between participants of one process stays in the process (Fast DDS's intra-process delivery):
no shared-memory or socket hop, no process of its own to wake per message, no imports to
repeat per node.

Its surface is a child process's, for code that watches either: :meth:`NodeThread.poll` is
None while the node runs, then its exit status (what ``run_node`` would exit with: 0, 1 for a
FlexlinkError or a failure); :meth:`NodeThread.request_stop` is the stop signal
(:func:`~flexlink_common.ros_executor.request_stop` of its Context); :meth:`NodeThread.stop`
requests the stop and waits, and shuts the Context down if the node outlives the wait (a
process would be killed). The node's log lines go where this process's rclpy logging sends
them (its stderr, /rosout); :meth:`NodeThread.log` holds the line or traceback it ended with.
"""

import threading
import traceback
from collections.abc import Callable
from typing import Generic, TypeVar

import rclpy
from rclpy.context import Context
from rclpy.node import Node

from flexlink_common.ros_executor import exit_status_of, request_stop, serve

NodeT = TypeVar('NodeT', bound=Node)

STOP_TIMEOUT_S = 10.0  # wall time a node gets to stop when asked, as a child process [s]
#: Wall time a node still running is given after the forced shutdown of its Context [s].
FORCED_JOIN_S = 5.0


class NodeThread(Generic[NodeT]):
    """One node, built and served in a thread of its own, in a Context of its own.

    Parameters
    ----------
    name : str
        What the node is called in its exit line and errors, e.g. ``flexlink_sim/sim_node``.
    make_node : callable
        Builds the node in the Context it is given, e.g.
        ``lambda context: SimNode(context=context, cli_args=['--ros-args', ...])``.
    run : callable, optional
        The node's run, as ``run_node``'s (returns the exit status, None for 0); default:
        spin it with the executor its ``executor_name`` names.
    """

    def __init__(self, name: str, make_node: Callable[[Context], NodeT],
                 run: Callable[[NodeT], int | None] | None = None) -> None:
        self.name = name
        self.context = Context()
        # No arguments: rclpy would read this process's sys.argv, whose --ros-args are not
        # the node's (its own come with it, as cli_args).
        rclpy.init(args=[], context=self.context)
        self._make_node = make_node
        self._run = run
        self._status: int | None = None
        self._ended = ''  # the fatal line or the traceback the node ended with
        self._thread = threading.Thread(target=self._main, name=name, daemon=True)
        self._thread.start()

    def _main(self) -> None:
        node: NodeT | None = None
        status = 1
        try:
            node = self._make_node(self.context)
            status = serve(node, self.name, self._run)
        except Exception as err:
            ending = exit_status_of(err, self.name, built=node is not None,
                                    context=self.context)
            if ending is None:
                self._ended = traceback.format_exc()
            else:
                status, self._ended = ending
        finally:
            try:
                if node is not None:
                    node.destroy_node()  # type: ignore[no-untyped-call]  # rclpy: unannotated
            finally:
                rclpy.try_shutdown(context=self.context)
                self._status = status

    def poll(self) -> int | None:
        """Return None while the node runs, then its exit status."""
        return None if self._thread.is_alive() else self._status

    def running(self) -> bool:
        """Return True while the node runs."""
        return self._thread.is_alive()

    def log(self) -> str:
        """Return the fatal line or traceback the node ended with ('' while it runs, or none)."""
        return self._ended

    def request_stop(self) -> None:
        """Ask the node to stop, as a stop signal asks its executable."""
        request_stop(self.context)

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> int:
        """Request the stop and wait ``timeout_s`` [s]; then shut the Context down; the status.

        A node that has not returned in time is stopped as a killed process would be, by the
        shutdown of its Context under it; its status is then what it ended with.
        """
        self.request_stop()
        self._thread.join(timeout_s)
        if self._thread.is_alive():
            rclpy.try_shutdown(context=self.context)
            self._thread.join(FORCED_JOIN_S)
        return 1 if self._status is None else self._status
