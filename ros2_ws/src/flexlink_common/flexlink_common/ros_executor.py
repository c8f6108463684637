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

from collections.abc import Callable
from typing import Any, TypeVar

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.subscription import Subscription

from flexlink_common.errors import FlexlinkError

NodeT = TypeVar('NodeT', bound=Node)

EXECUTOR_POLL_S = 0.1  # wake-up period of the spin_once loop, to notice a shutdown [s]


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


def spin(node: Node, name: str = 'single_threaded') -> None:
    """Spin ``node`` with the named executor until the context shuts down.

    Raises
    ------
    KeyboardInterrupt, ExternalShutdownException
        On SIGINT / shutdown, for the caller's Jazzy main() idiom to catch.
    """
    executor = make_executor(name)
    executor.add_node(node)
    try:
        if name == 'events':
            # EventsExecutor.spin() of rclpy 7.1.6 was seen pinning a core at 95 % while
            # passing no message between processes; spin_once in a loop behaves.
            while rclpy.ok(context=node.context):
                executor.spin_once(timeout_sec=EXECUTOR_POLL_S)
        else:
            executor.spin()
    except RuntimeError:
        # rclpy 7.1.6 raises "Unable to convert call argument" from take_message when SIGINT
        # shuts the context down in the middle of a take: that is a shutdown, not a failure.
        if rclpy.ok(context=node.context):
            raise
    finally:
        executor.shutdown()


def run_node(make_node: Callable[[], NodeT], name: str, args: list[str] | None = None,
             run: Callable[[NodeT], None] | None = None) -> None:
    """Run a node the Jazzy main() way, for every flexlink node in one place.

    ``rclpy.init``; build the node; spin it with the executor its ``executor_name`` names
    (default single-threaded), or hand it to ``run``; end quietly on SIGINT; on a
    FlexlinkError at start-up (an invalid parameter override) log it fatally and exit 1;
    always destroy the node (a node that must flush something does it in destroy_node) and
    ``rclpy.try_shutdown``. An error raised once the context is shut down (SIGINT in the
    middle of the node's construction) ends quietly too.

    Raises
    ------
    SystemExit
        With status 1 if building or running the node raised a FlexlinkError.
    """
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        if run is None:
            spin(node, getattr(node, 'executor_name', 'single_threaded'))
        else:
            run(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except FlexlinkError as err:
        get_logger(name).fatal(str(err))
        raise SystemExit(1) from None
    except Exception:
        # A SIGINT that comes while the node is still being built shuts the context down
        # under it, and rclpy raises from whatever call was under way (e.g. RCLError "Failed
        # to publish: publisher's context is invalid" from a parameter declaration): that is
        # a shutdown too. With the context still up it is a failure.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            _destroy(node)
        rclpy.try_shutdown()


def _destroy(node: Node) -> None:
    # Called on a value typed Node, rclpy's unannotated destroy_node (the node's override, if
    # any, at run time) is a call mypy's untyped_calls_exclude forgives; on a NodeT it is not.
    node.destroy_node()
