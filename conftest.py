"""Test harness shared by every test of the repository (launch-free ROS 2 integration tests).

- The whole run gets its own ROS_DOMAIN_ID (reserved with domain_coordinator, the mechanism
  ament_cmake_ros uses) and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, so nothing leaves the
  loopback and parallel runs never see each other.
- ``ros_context`` gives a test its own rclpy Context; ``ros_node`` a node with an executor.
- ``start_executable`` starts an installed executable, resolved through the ament index exactly
  as ``ros2 run PKG EXE`` does, in its own process group, and always reaps it
  (:class:`flexlink_tools.processes.RosProcess`).
- ``wait_until`` spins an executor until a condition holds or a deadline passes (no fixed sleeps).
"""

import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent


@pytest.fixture(scope='session', autouse=True)
def ros_domain() -> Iterator[int]:
    """Reserve a ROS domain for the whole run and keep discovery on the loopback."""
    import domain_coordinator

    with domain_coordinator.domain_id() as domain:
        saved = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')}
        os.environ['ROS_DOMAIN_ID'] = str(domain)
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        try:
            yield int(domain)
        finally:
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value


@pytest.fixture
def ros_context(ros_domain: int) -> Iterator[object]:
    """A fresh rclpy Context for one test (rclpy's own tests do the same)."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


class RosTestNode:
    """A node plus an executor in the test's context."""

    def __init__(self, ctx: object, name: str) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.node = rclpy.create_node(name, context=ctx)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)

    def spin_until(self, condition: Callable[[], bool], timeout_s: float) -> bool:
        """Spin until condition() is true; return False when the deadline passes first."""
        deadline = time.monotonic() + timeout_s
        while not condition():
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return False
            self.executor.spin_once(timeout_sec=min(0.05, remaining))
        return True

    def parameter_client(self, node_name: str, timeout_s: float = 20.0) -> object:
        """An AsyncParameterClient of ``node_name`` whose services are ready."""
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(self.node, node_name)
        assert self.spin_until(lambda: client.services_are_ready(), timeout_s), \
            f'parameter services of {node_name} not ready after {timeout_s} s'
        return client

    def call(self, future: object, timeout_s: float = 20.0) -> object:
        """Spin until ``future`` is done and return its result."""
        assert self.spin_until(future.done, timeout_s), f'no answer after {timeout_s} s'
        return future.result()

    def set_remote(self, node_name: str, params: list[object], atomically: bool = False,
                   timeout_s: float = 20.0) -> list[object]:
        """Set parameters of another node, as ``ros2 param set`` does; return the results."""
        client = self.parameter_client(node_name, timeout_s)
        if atomically:
            return [self.call(client.set_parameters_atomically(params), timeout_s).result]
        return list(self.call(client.set_parameters(params), timeout_s).results)

    def get_remote(self, node_name: str, names: list[str], timeout_s: float = 20.0) -> list:
        """Get parameter values of another node as Python values."""
        from rclpy.parameter import parameter_value_to_python

        client = self.parameter_client(node_name, timeout_s)
        values = self.call(client.get_parameters(names), timeout_s).values
        return [parameter_value_to_python(v) for v in values]

    def close(self) -> None:
        self.executor.remove_node(self.node)
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def ros_node(ros_context: object, request: pytest.FixtureRequest) -> Iterator[RosTestNode]:
    """A test-side node; its name is derived from the test's name."""
    name = 'test_' + ''.join(c if c.isalnum() else '_' for c in request.node.name)[:40]
    node = RosTestNode(ros_context, name)
    try:
        yield node
    finally:
        node.close()


@pytest.fixture
def start_executable(tmp_path: Path, ros_domain: int) -> Iterator[Callable[..., object]]:
    """Factory: start_executable(package, executable, *ros_args) -> RosProcess, reaped after."""
    from flexlink_tools.processes import RosProcess

    started: list[RosProcess] = []

    def start(package: str, executable: str, *ros_args: str) -> RosProcess:
        log = tmp_path / f'{executable}-{len(started)}.log'
        proc = RosProcess(package, executable, list(ros_args), log)
        started.append(proc)
        return proc

    try:
        yield start
    finally:
        for proc in started:
            proc.stop()


@pytest.fixture(scope='session')
def script_module() -> Callable[[str], object]:
    """Return an importer of a module of scripts/ by name (with scripts/ on the path meanwhile).

    The scripts import each other by their bare names, as ``scripts/flexlink`` runs them.
    """
    import importlib
    import sys

    def load(name: str) -> object:
        sys.path.insert(0, str(ROOT / 'scripts'))
        try:
            return importlib.import_module(name)
        finally:
            sys.path.remove(str(ROOT / 'scripts'))
    return load
