"""A node in a thread of this process, run as its executable runs it (ros_node_thread).

The thread has the surface of a child process (poll, request_stop, stop, log) and the ending of
run_node: status 0 after a requested stop, 1 and one line for a FlexlinkError, 1 and the
traceback for a failure, the run's own status otherwise. ros_pipeline runs a closed loop's
nodes so (``in_process``); the pipeline tests use it (tests/test_demo_interfaces.py,
tests/test_schedule_pipeline.py, the auto-retune run of tests/test_identifier_node.py).
"""

import time

import pytest
from flexlink_common.ros_node_thread import NodeThread

WAIT_S = 30.0  # wall time a node thread gets to start or end on a loaded machine [s]


def _wait(condition, timeout_s: float = WAIT_S) -> bool:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def _shaper_thread(namespace: str, *ros_args: str):
    from flexlink_shaper.shaper_node import ShaperNode

    cli_args = ['--ros-args', '-r', f'__ns:={namespace}', *ros_args]
    return NodeThread('flexlink_shaper/shaper_node',
                      lambda context: ShaperNode(context=context, cli_args=cli_args))


def test_a_node_thread_serves_until_its_own_stop_and_ends_with_0(ros_node) -> None:
    first = _shaper_thread('/first', '-p', 'shaper_type:=zv')
    second = _shaper_thread('/second')
    try:
        # built from its executable's arguments, and reachable over DDS from another Context
        assert ros_node.get_remote('/first/shaper_node', ['shaper_type'],
                                   timeout_s=WAIT_S) == ['zv']
        assert ros_node.get_remote('/second/shaper_node', ['shaper_type'],
                                   timeout_s=WAIT_S) == ['ei2']
        assert first.poll() is None and first.running()
        first.request_stop()
        assert _wait(lambda: first.poll() is not None), 'the stop was not taken'
        assert first.poll() == 0 and first.log() == ''
        assert not first.context.ok()  # its Context is shut down with it
        # the stop was the first node's alone
        assert second.poll() is None and second.context.ok()
        assert ros_node.get_remote('/second/shaper_node', ['shaper_type'],
                                   timeout_s=WAIT_S) == ['ei2']
    finally:
        assert second.stop() == 0, second.log()
        first.stop()


def test_the_processs_own_ros_arguments_are_not_the_nodes(ros_domain, monkeypatch) -> None:
    """rclpy.init reads sys.argv when given no arguments: the host's remaps are not the node's."""
    from rclpy.node import Node

    monkeypatch.setattr('sys.argv', ['host', '--ros-args', '-r', '__ns:=/host'])
    names: list[str] = []

    def make(context):
        node = Node('guest', context=context)
        names.append(node.get_fully_qualified_name())
        return node

    thread = NodeThread('guest', make, lambda node: 0)
    assert _wait(lambda: thread.poll() is not None)
    assert thread.poll() == 0 and names == ['/guest']


def test_an_invalid_override_ends_the_thread_with_1_and_one_line(ros_domain) -> None:
    thread = _shaper_thread('/bad', '-p', 'frequencies_hz:=[-1.0]')
    assert _wait(lambda: thread.poll() is not None), 'the node did not end'
    assert thread.poll() == 1
    assert thread.log().startswith('frequencies_hz') and '\n' not in thread.log()
    assert not thread.context.ok()


def test_a_failure_of_the_run_is_1_with_its_traceback_and_a_status_is_kept(ros_domain) -> None:
    from rclpy.node import Node

    def fail(node: Node) -> None:
        msg = 'the run broke'
        raise RuntimeError(msg)

    def make(context):
        return Node('failing', context=context)

    failed = NodeThread('failing', make, fail)
    kept = NodeThread('kept', make, lambda node: 3)
    assert _wait(lambda: failed.poll() is not None and kept.poll() is not None)
    assert failed.poll() == 1
    assert 'Traceback' in failed.log() and 'RuntimeError: the run broke' in failed.log()
    assert kept.poll() == 3 and kept.log() == ''


def test_a_node_that_ignores_the_stop_is_shut_down_under_it(ros_domain) -> None:
    import rclpy
    from rclpy.node import Node

    def deaf(node: Node) -> int:
        while rclpy.ok(context=node.context):  # not ros_executor.running: deaf to the request
            time.sleep(0.01)
        return 0

    thread = NodeThread('deaf', lambda context: Node('deaf', context=context), deaf)
    start = time.monotonic()
    assert thread.stop(timeout_s=0.2) == 0, thread.log()
    assert thread.poll() == 0 and not thread.context.ok()
    assert time.monotonic() - start < WAIT_S


def test_a_run_in_this_process_refuses_what_it_cannot_run(tmp_path, ros_domain) -> None:
    from flexlink_tools.ros_pipeline import (
        ClosedLoopRun,
        PipelineError,
        Placement,
        RunSpec,
        node_thread,
    )

    with pytest.raises(PipelineError, match=r'^flexlink_tools/replay cannot run in this '
                                            r'process \(it runs: command_generator, '):
        node_thread('flexlink_tools', 'replay', [])
    with pytest.raises(PipelineError, match=r"^/zv: a run in this process has no placement, "
                                            r"got one for \['shaper_node'\]"):
        ClosedLoopRun(RunSpec('zv'), tmp_path, {'shaper_node': Placement()}, in_process=True)


def test_every_node_a_run_holds_in_process_is_an_installed_executable() -> None:
    import importlib

    from flexlink_tools.processes import executable_path
    from flexlink_tools.ros_pipeline import NODE_CLASSES

    packages = {'recorder': 'flexlink_tools', 'command_generator': 'flexlink_tools',
                'identifier_node': 'flexlink_tools', 'shaper_node': 'flexlink_shaper',
                'trajectory_shaper_node': 'flexlink_shaper', 'sim_node': 'flexlink_sim'}
    assert set(NODE_CLASSES) == set(packages)
    for executable, (module, class_name, run_name) in NODE_CLASSES.items():
        assert executable_path(packages[executable], executable).is_file()
        assert module.startswith(packages[executable] + '.')
        node_class = getattr(importlib.import_module(module), class_name)
        assert run_name is None or callable(getattr(node_class, run_name))
