"""A node's logger, typed, for the nodes' code to log through, and its caller lookup warmed.

rclpy 7.1 leaves ``Node.get_logger`` unannotated. mypy's ``untyped_calls_exclude = ['rclpy']``
(pyproject.toml) forgives an unannotated call by the qualified name of the method *as called*:
``self.get_logger()`` inside a ``Node`` subclass is ``<subclass>.get_logger``, which is not
under ``rclpy`` and so counts as an untyped call in typed code; called on a value typed
``Node`` it is ``rclpy.node.Node.get_logger`` and is forgiven.
"""

import inspect

from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node


def node_logger(node: Node) -> RcutilsLogger:
    """Return ``node.get_logger()`` (the logger named after the node)."""
    logger: RcutilsLogger = node.get_logger()
    return logger


def warm_caller_lookup() -> None:
    """Map the file of every module loaded so far, as rclpy's logger's first call would.

    rclpy's logger finds the caller of each message with ``inspect.getframeinfo``, and the
    first such lookup after imports maps the file of every module loaded since
    (``inspect.getmodule``, a ``realpath`` per module): tens of milliseconds with rclpy, numpy
    and scipy loaded, paid by a node's first warning, in its command path, with the commands
    behind it waiting. Called once the node is built (its start-up imports done), it leaves a
    later message only its own caller to look up (docs/design/shaper_performance.md has the
    times).
    """
    frame = inspect.currentframe()
    if frame is not None:
        inspect.getframeinfo(frame)
