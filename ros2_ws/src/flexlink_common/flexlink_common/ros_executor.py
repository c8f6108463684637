"""The executors a flexlink node can spin with, by their ``executor`` parameter name.

``rclpy.experimental.EventsExecutor`` dispatches with less Python overhead than the default
``SingleThreadedExecutor``: it waits in C++ and, when a subscription's new-message event fires,
takes every message the event counts in one wakeup (in rclpy 7.1.6), where the default
rebuilds a wait set in Python for each one. On a 2-core machine it kept up with about 7 k msg/s
where the default dropped above about 3 k. shaper_node, the recorder and identifier_node
spin with it by default, sim_node and command_generator always (docs/design/test_suite.md
has their CPU per run with either), and scripts/bench_shaper.py measures shaper_node against
an events relay.
"""

import faulthandler
import signal
import sys
import threading
import time
import weakref
from collections.abc import Callable
from types import FrameType
from typing import Any, TypeVar

import rclpy
from rclpy._rclpy_pybind11 import RCLError, UnknownROSArgsError  # defined there only
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock

from flexlink_common.errors import FlexlinkError
from flexlink_common.process_signals import STACKS_SIGNAL, STOP_SIGNALS
from flexlink_common.ros_logging import warm_caller_lookup

NodeT = TypeVar('NodeT', bound=Node)

EXECUTOR_POLL_S = 0.1  # wake-up period of the spin_once loop, to notice a stop request [s]
#: Longest wait at exit for the reliable readers to acknowledge what the node published [s]:
#: the 5 s ``ros2 launch`` leaves between its SIGINT and its SIGTERM.
HANDOVER_TIMEOUT_S = 5.0

_stop_requested = threading.Event()
#: Contexts whose nodes are asked to stop (:func:`request_stop`): a node thread's stop signal.
_stopping: 'weakref.WeakSet[Context]' = weakref.WeakSet()


def running(context: Context | None = None) -> bool:
    """Return True until a stop is requested or ``context`` shut down.

    A stop is requested by a stop signal to the process (:func:`run_node`) or, for the nodes
    of one context, by :func:`request_stop`. The spin loops of the flexlink nodes test this
    instead of ``rclpy.ok()``: a stop request leaves the context valid, so that the node can
    still hand over what it published.
    """
    # (None, rclpy's default context, is never in the set: a WeakSet holds no None)
    return not _stop_requested.is_set() and context not in _stopping and rclpy.ok(context=context)


def request_stop(context: Context) -> None:
    """Ask the spin loops of ``context``'s nodes to return, as a stop signal asks a process's."""
    _stopping.add(context)


def _on_stop_signal(signum: int, frame: FrameType | None) -> None:
    _stop_requested.set()


def make_executor(name: str, context: Context | None = None) -> Executor:
    """Return a new executor: 'single_threaded' or 'events', of ``context`` (default rclpy's)."""
    if name == 'events':
        return EventsExecutor(context=context)
    if name == 'single_threaded':
        return SingleThreadedExecutor(context=context)
    msg = f"executor must be 'single_threaded' or 'events', got {name!r}"
    raise ValueError(msg)


def take_pending(subscription: Subscription, callback: Callable[[Any], None]) -> int:
    """Hand every message waiting in ``subscription``'s queue to ``callback``; return how many.

    rclpy 7.1.6's EventsExecutor takes as many messages as the middleware's new-message events
    count; on a loaded machine it was seen to leave messages in a reliable subscription's
    queue with no event to come (a stream that ends with some of its last commands never
    taken). A node that must answer every message calls this periodically: it takes what is
    left, the way the executors take (``Subscription.handle.take_message``), and costs one
    empty take when nothing is.
    """
    taken = 0
    with subscription.handle:
        while True:
            got = subscription.handle.take_message(subscription.msg_type, subscription.raw)
            if got is None:
                return taken
            callback(got[0])
            taken += 1


def take_pending_clock(node: Node) -> int:
    """Hand the /clock messages waiting in ``node``'s queues to its callbacks; return how many.

    On simulated time a node's clock is the newest /clock message its executor has handed to
    rclpy's time source (a subscription of the node's, ``rosgraph_msgs/Clock``). A node that
    takes its inputs ahead of the executor (:func:`take_pending`) takes these first: else it
    times them on a clock that lags them by as long as the executor does, times the real-time
    factor (docs/design/demo_interfaces.md).
    """
    return sum(take_pending(subscription, subscription.callback)
               for subscription in node.subscriptions if subscription.msg_type is Clock)


def spin(node: Node, name: str = 'single_threaded') -> None:
    """Spin ``node`` with the named executor until a stop is requested or the context shuts down.

    A loop of ``spin_once`` with a timeout, for either executor: it notices a stop request
    (:func:`running`) within ``EXECUTOR_POLL_S``; and rclpy 7.1.6's ``EventsExecutor.spin()``
    was seen pinning a core at 95 % while passing no message between processes.

    Raises
    ------
    KeyboardInterrupt, ExternalShutdownException
        On an interrupt or a shutdown from elsewhere, for the caller's Jazzy main() idiom.
    """
    executor = make_executor(name, node.context)
    executor.add_node(node)
    try:
        while running(node.context):
            executor.spin_once(timeout_sec=EXECUTOR_POLL_S)
    except RuntimeError:
        # rclpy 7.1.6 raises "Unable to convert call argument" from take_message when the
        # context shuts down in the middle of a take: that is a shutdown, not a failure.
        if rclpy.ok(context=node.context):
            raise
    finally:
        executor.shutdown()


def _one_line(err: BaseException) -> str:
    """Return ``err``'s message in one line (rclpy's name errors add the name, then a caret)."""
    lines = [line.strip() for line in str(err).splitlines()]
    return ' '.join(line for line in lines if line and set(line) != {'^'})


def run_node(make_node: Callable[[], NodeT], name: str, args: list[str] | None = None,
             run: Callable[[NodeT], int | None] | None = None) -> None:
    """Run a node the Jazzy main() way, for every flexlink node in one place.

    ``rclpy.init`` without rclpy's signal handlers; build the node; spin it with the executor
    its ``executor_name`` names (default single-threaded), or hand it to ``run``, until a stop
    signal (``STOP_SIGNALS``) or the end of ``run`` (a node whose output must be complete
    before the hand-over, as the recorder's bag, finishes it there); hand over what it
    published; destroy the node (a node that must flush something does it in destroy_node);
    ``rclpy.try_shutdown``;
    ignore the stop signals until the process exits. It is a process's main
    (:class:`flexlink_common.ros_node_thread.NodeThread` runs a node the same way in a thread).
    From the start, ``STACKS_SIGNAL`` (SIGUSR1) prints every thread's Python stack to stderr.

    The stop signals only request a stop (:func:`running`): rclpy's own handler shuts the
    context down at once, and a node's publishers can then neither publish (a callback under
    way fails) nor wait for their readers. A reliable writer that exits takes with it what a
    reader has not acknowledged yet, with no loss reported anywhere: a reader that lags, being
    starved of CPU, lost the writer's last messages so. So after the spin every publisher of
    the node waits until its reliable readers have acknowledged everything (all of them in
    ``HANDOVER_TIMEOUT_S``, a warning if that passes); best-effort ones return at once. The
    wait goes at the middleware's pace: a reader that lost messages (a full shared-memory port)
    gets them again after the writer's next heartbeat (docs/design/node_tests.md has the times).

    On a FlexlinkError at start-up (an invalid parameter override) the node logs it fatally
    and exits 1; so on rclpy's own refusal of an override (a value of the wrong type, or
    outside the parameter's declared range) or of a name, and, written to stderr, on rcl's
    refusal of the command line (a remap or override it cannot parse): one line each, no
    traceback (:func:`exit_status_of`). An interrupt (KeyboardInterrupt), or an error raised
    once the context is shut down from elsewhere, ends quietly. A ``run`` that returns a
    non-zero status (the recorder's failed write) makes the process exit with it.

    Raises
    ------
    SystemExit
        With status 1 if building or running the node raised a FlexlinkError, or rclpy or rcl
        refused the start-up arguments; with the status ``run`` returned if not 0.
    """
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except (RCLError, UnknownROSArgsError) as err:
        what = ('ROS arguments rcl does not know' if isinstance(err, UnknownROSArgsError)
                else 'invalid --ros-args')
        print(f'{name}: {what}: {_one_line(err)}', file=sys.stderr, flush=True)
        raise SystemExit(1) from None
    # Kept until the process exits: a stop signal during the hand-over or the teardown (a
    # second Ctrl-C, launch's SIGTERM after its SIGINT) only asks again. Put back, Python's
    # own SIGINT handler raised KeyboardInterrupt in the teardown and the process died of
    # that SIGINT (status -2).
    for signum in STOP_SIGNALS:
        signal.signal(signum, _on_stop_signal)
    faulthandler.register(STACKS_SIGNAL, all_threads=True)  # where a hung node is stuck
    node = None
    status = 0
    try:
        node = make_node()
        status = serve(node, name, run)
    except KeyboardInterrupt:
        pass
    except Exception as err:
        ending = exit_status_of(err, name, built=node is not None)
        if ending is None:
            raise
        status = ending[0]
    finally:
        if node is not None:
            _destroy(node)
        rclpy.try_shutdown()
        # The stop is done: a stop signal from here to the exit has nothing left to ask, and is
        # ignored. Left handled, it killed the process (status -15 or -2): at finalisation
        # Python puts SIG_DFL back for every signal it handles, ignored ones excepted.
        for signum in STOP_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)
    if status:
        raise SystemExit(status)


def serve(node: NodeT, name: str, run: Callable[[NodeT], int | None] | None = None) -> int:
    """Run a built node until it stops, then hand over what it published; return its status.

    What :func:`run_node` does between building the node and destroying it, in one place for
    a process's main and a node thread: spin ``node`` with the executor its
    ``executor_name`` names (default single-threaded) until a stop is requested
    (:func:`running`), or hand it to ``run``; then wait for its reliable readers
    (:func:`hand_over`, a warning naming ``name``'s logger if they are late). Returns what
    ``run`` returned (None: 0), 0 after a spin.
    """
    warm_caller_lookup()  # not in the first warning's callback
    if run is None:
        spin(node, getattr(node, 'executor_name', 'single_threaded'))
        status = None
    else:
        status = run(node)
    if not hand_over(node, HANDOVER_TIMEOUT_S) and rclpy.ok(context=node.context):
        get_logger(name).warning(
            f'a reliable reader had not acknowledged everything after '
            f'{HANDOVER_TIMEOUT_S} s: it may miss the last messages')
    return status or 0


def exit_status_of(err: Exception, name: str, built: bool,
                   context: Context | None = None) -> tuple[int, str] | None:
    """Return the exit status and the line an error ends a node with; None for a failure.

    ``err`` came out of building (``built`` False) or running a node of ``context``: a
    FlexlinkError (an invalid parameter override), or before the node was built rclpy's own
    refusal of an override or a name, is logged fatally in one line and gives 1; an error once
    the context is shut down from elsewhere (rclpy raises from whatever call was under way,
    e.g. RCLError "Failed to publish: publisher's context is invalid") is a shutdown and gives
    0 (no line). Anything else, with the context still up, is a failure: None, for the caller
    to raise or report with its traceback.
    """
    if isinstance(err, ExternalShutdownException):
        return 0, ''
    if isinstance(err, FlexlinkError):
        line = str(err)
    elif isinstance(err, (ParameterException, NameValidationException)) and not built:
        line = _one_line(err)
    elif rclpy.ok(context=context):
        return None
    else:
        return 0, ''
    get_logger(name).fatal(line)
    return 1, line


def hand_over(node: Node, timeout_s: float) -> bool:
    """Wait until the reliable readers have acknowledged what ``node``'s publishers sent.

    All publishers share ``timeout_s`` [s]; nothing is waited for once the context is shut
    down. Returns True if every one was acknowledged in time.
    """
    if not rclpy.ok(context=node.context):
        return False
    deadline = time.monotonic() + timeout_s
    acked = True
    for publisher in node.publishers:
        left_s = max(0.0, deadline - time.monotonic())
        acked = publisher.wait_for_all_acked(Duration(seconds=left_s)) and acked
    return acked


def _destroy(node: Node) -> None:
    # Called on a value typed Node, rclpy's unannotated destroy_node (the node's override, if
    # any, at run time) is a call mypy's untyped_calls_exclude forgives; on a NodeT it is not.
    node.destroy_node()
