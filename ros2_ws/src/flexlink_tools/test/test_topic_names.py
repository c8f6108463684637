"""The namespace rule of topic_names against rclpy's own (the module needs ROS: rclpy)."""

import pytest
from flexlink_tools.topic_names import in_namespace, namespace_error
from rclpy.exceptions import InvalidNamespaceException
from rclpy.validate_full_topic_name import validate_full_topic_name
from rclpy.validate_namespace import validate_namespace


@pytest.mark.parametrize('namespace', ['/a', '/a/b', '/a__b', '/_a', '/a1', '/1a', '/a//b', '/~',
                                       '/{x}', '/a b', '/\u00e4', '/a-b', '/a.b'])
def test_namespace_error_agrees_with_rclpy(namespace):
    try:
        validate_namespace(namespace)
        valid = True
    except InvalidNamespaceException:
        valid = False
    assert (namespace_error(namespace) == '') == valid


@pytest.mark.parametrize('namespace', ['retuned', '/a/b/', '//x'])
def test_a_topic_moved_into_a_valid_namespace_is_a_valid_topic(namespace):
    assert namespace_error(namespace) == ''
    validate_full_topic_name(in_namespace('/zv/cmd_accel_raw', namespace))
