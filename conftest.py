"""Test harness shared by every test of the repository (launch-free ROS 2 integration tests).

- A test that needs ROS is marked ``ros`` by the rules below; it gets the run's own
  ROS_DOMAIN_ID (reserved with domain_coordinator, the mechanism ament_cmake_ros uses) and an
  environment whose discovery and data stay on the loopback interface
  (scripts/ros_isolation.py), so that parallel runs never see each other.
- ``--no-ros`` (the stock-libs lane, ``scripts/flexlink test --stock-libs``) runs only the
  tests that need no ROS: the others are deselected by those rules, never skipped, and the run
  ends with how many of each there were. domain_coordinator and rclpy are imported only by the
  ROS fixtures, so this file loads without ROS.
- ``ros_context`` gives a test its own rclpy Context; ``ros_node`` a node with an executor.
- ``start_in_process`` builds a node class in the test's process and Context, spun with
  ``ros_node`` (tests/in_process.py), and always destroys it.
- ``start_executable`` starts an installed executable, resolved through the ament index exactly
  as ``ros2 run PKG EXE`` does, in its own process group, and always reaps it
  (:class:`flexlink_tools.processes.RosProcess`).
- ``wait_until`` spins an executor until a condition holds or a deadline passes (no fixed sleeps).

A test needs ROS when (the rules, in this order):
1. it uses a ROS fixture: every one of them depends on ``ros_domain``;
2. its module imports a ROS package at module level (rclpy, the ament index, launch, any
   ``*_msgs`` / ``*_interfaces`` package, domain_coordinator) or a ROS-side flexlink module
   (``*_node``, ``ros_*``) — such a module cannot even be imported without ROS;
3. it is listed in ``ROS_THROUGH_SUBPROCESS``: it starts nodes through a script, or runs a
   script through ``scripts/flexlink``, which checks the ROS environment first.
"""

import ast
import importlib.util
import os
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from tests import suite_order

ROOT = Path(__file__).resolve().parent
#: Wall time after which a parameter get without an answer is sent again [s]: the whole of a
#: test of tests/test_params_files.py takes 0.4-0.6 s here; a dropped response never comes.
GET_RETRY_S = 5.0
ROS_FIXTURE = 'ros_domain'
ROS_PACKAGES = frozenset({'rclpy', 'ament_index_python', 'launch', 'launch_ros',
                          'launch_testing', 'rosidl_runtime_py', 'rosbag2_py',
                          'domain_coordinator'})
ROS_THROUGH_SUBPROCESS = {
    'tests/test_demo.py': 'scripts/demo.py starts the nodes',
    'tests/test_demo_interfaces.py': "scripts/demo.py's runs start the nodes",
    'tests/test_bench_shaper.py': 'scripts/bench_shaper.py starts the nodes',
    'tests/test_bench_sim.py': 'scripts/bench_sim.py starts sim_node',
    'tests/test_scripts_entry.py': 'scripts/flexlink checks the ROS environment first',
}
# Tests that need no ROS but whose verdict does not carry over to the --no-ros lane's libraries.
NOT_ON_STOCK_LIBS = {
    'tests/test_lint.py::test_mypy_strict_clean':
        "mypy --strict checks the code against the stubs of the pinned numpy 2, the main lane's",
    'ros2_ws/src/flexlink_tools/test/test_bag_io.py::test_schemas_embed_the_msg_files_with_comments':
        'compares with the .msg files as colcon installs them; the lane has no built workspace',
}
NO_ROS = '--no-ros'


def _load_isolation() -> object:
    spec = importlib.util.spec_from_file_location('ros_isolation',
                                                  ROOT / 'scripts' / 'ros_isolation.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


ros_isolation = _load_isolation()


def is_ros_module(name: str) -> bool:
    """True if importing module ``name`` needs a ROS install."""
    parts = name.split('.')
    if parts[0] in ROS_PACKAGES or parts[0].endswith(('_msgs', '_interfaces')):
        return True
    return parts[0].startswith('flexlink_') and len(parts) > 1 \
        and (parts[-1].endswith('_node') or parts[-1].startswith('ros_'))


def module_level_imports(path: Path) -> Iterator[str]:
    """Names imported by the statements that run when ``path`` is imported (not in functions)."""
    pending = list(ast.parse(path.read_text(), str(path)).body)
    while pending:
        node = pending.pop()
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module
            yield from (f'{node.module}.{alias.name}' for alias in node.names)
        elif isinstance(node, (ast.If, ast.Try, ast.With)):
            for field in ('body', 'orelse', 'finalbody', 'handlers'):
                pending.extend(getattr(node, field, []))
        elif isinstance(node, ast.ExceptHandler):
            pending.extend(node.body)


_module_verdicts: dict[Path, str | None] = {}


def module_needs_ros(path: Path) -> str | None:
    """The reason the test module at ``path`` needs ROS as a whole (rules 2 and 3), or None."""
    path = Path(path).resolve()
    if path not in _module_verdicts:
        rel = path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else str(path)
        reason = ROS_THROUGH_SUBPROCESS.get(rel)
        if reason is None:
            ros = sorted({n.split('.')[0] if not n.startswith('flexlink_') else n
                          for n in module_level_imports(path) if is_ros_module(n)})
            reason = f'imports {", ".join(ros)}' if ros else None
        for name in module_level_imports(path):  # a test module built on another one
            other = ROOT / Path(*name.split('.')).with_suffix('.py')
            if reason is None and name.startswith('tests.') and other.is_file():
                inner = module_needs_ros(other)
                reason = None if inner is None else f'imports {name}, which {inner}'
        _module_verdicts[path] = reason
    return _module_verdicts[path]


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(NO_ROS, action='store_true',
                     help='run only the tests that need no ROS (the rules of conftest.py)')


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line('markers', 'ros: the test needs ROS (set by conftest.py)')
    config.addinivalue_line('markers', f'{suite_order.MARKER}(wall_s): a test of about wall_s '
                            'seconds, started early in its worker (tests/suite_order.py)')
    config.stash[_ignored] = {}
    config.stash[_deselected] = []
    config.stash[_other] = []
    if config.getoption(NO_ROS):
        sys.modules['rclpy'] = None  # a test that needs ROS but escaped the rules fails loudly


_ignored = pytest.StashKey[dict]()
_deselected = pytest.StashKey[list]()
_other = pytest.StashKey[list]()


def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    """With --no-ros, modules that need ROS as a whole are not imported (rules 2 and 3)."""
    if not config.getoption(NO_ROS) or collection_path.suffix != '.py' \
            or not collection_path.name.startswith('test_'):
        return None
    reason = module_needs_ros(collection_path)
    if reason is None:
        return None
    config.stash[_ignored][Path(collection_path)] = reason
    return True


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    keep, drop, other = [], [], []
    for item in items:
        if ROS_FIXTURE in getattr(item, 'fixturenames', ()) or module_needs_ros(item.path):
            item.add_marker(pytest.mark.ros)
            drop.append(item)
        elif item.nodeid in NOT_ON_STOCK_LIBS:
            other.append(item)
        else:
            keep.append(item)
    if config.getoption(NO_ROS) and (drop or other):
        config.hook.pytest_deselected(items=drop + other)
        config.stash[_deselected].extend(drop)
        config.stash[_other].extend(other)
        items[:] = keep
    # In an xdist worker (whose own --dist reads "no"): the order worksteal's split wants.
    workers = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '0'))
    items[:] = suite_order.spread(items, _long_running_wall_s, workers)


def _long_running_wall_s(item: pytest.Item) -> float | None:
    marker = item.get_closest_marker(suite_order.MARKER)
    return None if marker is None else float(marker.args[0])


def pytest_terminal_summary(terminalreporter: object, config: pytest.Config) -> None:
    if not config.getoption(NO_ROS):
        return
    import importlib.metadata as md

    stats = terminalreporter.stats
    ran = sum(len(stats.get(k, [])) for k in ('passed', 'failed', 'error', 'xfailed',
                                                'xpassed', 'skipped'))
    libs = ', '.join(f'{name} {md.version(name)}'
                     for name in ('numpy', 'scipy', 'matplotlib', 'PyYAML'))
    write = terminalreporter.write_line
    write(f'no-ROS lane: {ran} tests ran on Python {sys.version.split()[0]}, {libs}')
    write(f'no-ROS lane: deselected as needing ROS: {len(config.stash[_deselected])} tests '
          f'(a ROS fixture), {len(config.stash[_ignored])} modules not imported:')
    for path, reason in sorted(config.stash[_ignored].items()):
        write(f'  {Path(path).relative_to(ROOT)}: {reason}')
    for item in config.stash[_other]:
        write(f'no-ROS lane: deselected, main lane only: {item.nodeid}: '
              f'{NOT_ON_STOCK_LIBS[item.nodeid]}')


@pytest.fixture(autouse=True)
def _ros_environment(request: pytest.FixtureRequest) -> None:
    """Give ros_domain to every test marked ``ros`` (rule 3's start nodes through a script)."""
    if request.node.get_closest_marker('ros') is not None:
        request.getfixturevalue(ROS_FIXTURE)


@pytest.fixture(scope='session')
def ros_domain() -> Iterator[int]:
    """Reserve a ROS domain for the whole run and keep discovery on the loopback."""
    import domain_coordinator

    keys = ('ROS_DOMAIN_ID', ros_isolation.RANGE, *ros_isolation.PROFILE_VARS)
    with domain_coordinator.domain_id() as domain:
        saved = {k: os.environ.get(k) for k in keys}
        base = {k: v for k, v in os.environ.items() if k not in keys}
        base[ros_isolation.RANGE] = 'LOCALHOST'
        isolated = ros_isolation.loopback_env(base)
        isolated['ROS_DOMAIN_ID'] = str(domain)
        for key in keys:
            if key in isolated:
                os.environ[key] = isolated[key]
            else:
                os.environ.pop(key, None)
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

        # No parameters to serve: six services fewer in the wait set every spin rebuilds.
        self.node = rclpy.create_node(name, context=ctx, start_parameter_services=False)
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
        """Get parameter values of another node as Python values.

        A request without an answer after `GET_RETRY_S` is sent again (a get changes nothing):
        a node just started may have matched the request but not yet the client's response
        reader, and then drops the response ("failed to send response (timeout)", rmw_fastrtps).
        """
        from rclpy.parameter import parameter_value_to_python

        deadline = time.monotonic() + timeout_s
        client = self.parameter_client(node_name, timeout_s)
        while True:
            future = client.get_parameters(names)
            left_s = deadline - time.monotonic()
            if self.spin_until(future.done, min(GET_RETRY_S, max(0.0, left_s))) \
                    or left_s <= GET_RETRY_S:
                break
        values = self.call(future, max(0.0, deadline - time.monotonic())).values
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
def start_in_process(ros_node: RosTestNode) -> Iterator[Callable[..., object]]:
    """Factory: start_in_process(node_class, *ros_args, **node_kwargs) -> NodeUnderTest.

    The node is built in the test's Context, next to ``ros_node`` (tests/in_process.py); it is
    destroyed after the test, also when the test fails, and what a callback of it raised fails
    the test.
    """
    from tests.in_process import NodeUnderTest

    started: list[NodeUnderTest] = []

    def start(node_class: type, *ros_args: str, **node_kwargs: object) -> NodeUnderTest:
        started.append(NodeUnderTest(ros_node, node_class, ros_args, **node_kwargs))
        return started[-1]

    try:
        yield start
    finally:
        errors = [err for node in reversed(started) if (err := node.close()) is not None]
        if errors:
            raise errors[0]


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
    """Return an importer of a module of scripts/ by name (tests/cli_runner.py's)."""
    from tests.cli_runner import import_script

    return import_script
