"""A node's logger, typed, for the nodes' code to log through.

rclpy 7.1 leaves ``Node.get_logger`` unannotated. mypy's ``untyped_calls_exclude = ['rclpy']``
(pyproject.toml) forgives an unannotated call by the qualified name of the method *as called*:
``self.get_logger()`` inside a ``Node`` subclass is ``<subclass>.get_logger``, which is not
under ``rclpy`` and so counts as an untyped call in typed code; called on a value typed
``Node`` it is ``rclpy.node.Node.get_logger`` and is forgiven.
"""

from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node


def node_logger(node: Node) -> RcutilsLogger:
    """Return ``node.get_logger()`` (the logger named after the node)."""
    logger: RcutilsLogger = node.get_logger()
    return logger
