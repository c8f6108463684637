"""Topic lists in parameters, and moving a topic to another namespace (pure)."""

import re

_SEPARATORS = re.compile(r'[\s,]+')
#: A token of a ROS name: ASCII letters, digits and underscores, not starting with a digit
#: (rcl's rule, which rclpy's validate_namespace applies).
_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')


def split_topic_list(text: str) -> tuple[str, ...]:
    """Split a ``topics`` parameter at spaces or commas; drop empties and duplicates.

    The shared parameter table has no string-array type, so topic lists are one string.
    """
    return tuple(dict.fromkeys(name for name in _SEPARATORS.split(text) if name))


def in_namespace(topic: str, namespace: str) -> str:
    """Move ``topic`` into ``namespace``, keeping its base name; unchanged if namespace is ''.

    ``in_namespace('/zv/cmd_accel_raw', '/retuned')`` is ``'/retuned/cmd_accel_raw'``.
    """
    if not namespace.strip('/'):
        return topic
    return '/' + namespace.strip('/') + '/' + topic.rsplit('/', 1)[-1]


def namespace_error(namespace: str) -> str:
    """Return why ``namespace`` cannot hold topics, or '' if it can (end '/' aside).

    Leading and trailing '/' are dropped, as `in_namespace` does. Every token between the
    '/' must be a ROS name token (`_TOKEN`): no empty one, no other character (no '~' or '{}'
    substitution either). The topic's full length is rclpy's to check.
    """
    inner = namespace.strip('/')
    if not inner:
        return ''
    bad = next((t for t in inner.split('/') if not _TOKEN.fullmatch(t)), None)
    if bad is None:
        return ''
    what = 'an empty token (repeated /)' if not bad else f'the token {bad!r}'
    return (f'namespace {namespace!r} has {what}: each must be letters, digits and '
            f'underscores, not starting with a digit')
