"""The workspace layout and the executables, exactly as ``ros2 run`` sees them."""

import math
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory

ROOT = Path(__file__).resolve().parents[1]
NODES = [('flexlink_sim', 'sim_node'), ('flexlink_shaper', 'shaper_node')]
DISCOVERY_TIMEOUT_S = 20.0


@pytest.mark.parametrize(('package', 'executable'), NODES)
def test_executable_is_where_ros2_run_looks(package: str, executable: str) -> None:
    prefix = Path(get_package_prefix(package))
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
    assert marker.is_file()
    assert (Path(get_package_share_directory(package)) / 'package.xml').is_file()
    exe = prefix / 'lib' / package / executable
    assert exe.is_file()
    assert exe.stat().st_mode & 0o111


def test_msgs_package_is_indexed() -> None:
    share = Path(get_package_share_directory('flexlink_msgs'))
    assert (share / 'msg' / 'LinkState.msg').is_file()
    assert (share / 'msg' / 'ShaperStatus.msg').is_file()


@pytest.mark.parametrize(('package', 'executable'), NODES)
def test_node_starts_spins_and_stops_on_sigint(package, executable, start_executable,
                                               ros_node) -> None:
    proc = start_executable(package, executable)

    def node_visible() -> bool:
        return executable in ros_node.node.get_node_names()

    assert ros_node.spin_until(node_visible, DISCOVERY_TIMEOUT_S), proc.log()
    assert proc.popen.poll() is None, proc.log()
    assert proc.stop() == 0, proc.log()


# start-up arguments rclpy or rcl refuses, and the one line that says so (as ros2 run gives them)
BAD_START_ARGS = {
    'out of the declared range': (['-p', 'output_rate_hz:=-5.0'],
                                  r'\[FATAL\] .*Parameter output_rate_hz out of range'),
    'of the wrong type': (['-p', 'qos_depth:=2.5'],
                          r"\[FATAL\] .*'qos_depth' to '2.5' of type 'DOUBLE', expecting type "
                          r"'INTEGER'"),
    'a remap rcl cannot parse': (['-r', '__node:=1x'],
                                 r"^shaper_node: invalid --ros-args: .*'-r __node:=1x'"),
    'an argument rcl does not know': (['-r', '__ns:=/bad', 'ns'],
                                      r"^shaper_node: ROS arguments rcl does not know: \['ns'\]"),
}


@pytest.mark.parametrize('case', list(BAD_START_ARGS))
def test_start_up_arguments_the_stock_libraries_refuse_are_one_line(case, ros_domain) -> None:
    """Exit status 1 and one line naming what was wrong: no traceback."""
    import re

    args, line = BAD_START_ARGS[case]
    exe = Path(get_package_prefix('flexlink_shaper')) / 'lib' / 'flexlink_shaper' / 'shaper_node'
    done = subprocess.run([str(exe), '--ros-args', *args], capture_output=True, text=True,
                          timeout=60, check=False)
    assert done.returncode == 1, done.stdout + done.stderr
    assert 'Traceback' not in done.stderr + done.stdout, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert re.search(line, last), done.stderr


def test_sim_node_exchanges_link_state(start_executable, ros_node) -> None:
    from flexlink_msgs.msg import LinkState
    from geometry_msgs.msg import AccelStamped

    proc = start_executable('flexlink_sim', 'sim_node')
    states: list[LinkState] = []
    ros_node.node.create_subscription(LinkState, 'link_state', states.append, 10)
    pub = ros_node.node.create_publisher(AccelStamped, 'cmd_accel', 10)
    assert ros_node.spin_until(lambda: pub.get_subscription_count() > 0 and bool(states),
                               DISCOVERY_TIMEOUT_S), proc.log()
    command = AccelStamped()
    command.accel.linear.x = 0.5  # [m/s^2]

    def accelerating() -> bool:
        pub.publish(command)
        return bool(states) and math.isclose(states[-1].base_acceleration, 0.5)

    assert ros_node.spin_until(accelerating, DISCOVERY_TIMEOUT_S), proc.log()
    assert all(math.isfinite(s.tip_deflection) for s in states)


def test_shaper_node_answers_on_cmd_accel_and_status(start_executable, ros_node) -> None:
    from flexlink_msgs.msg import ShaperStatus
    from geometry_msgs.msg import AccelStamped

    proc = start_executable('flexlink_shaper', 'shaper_node')
    shaped: list[AccelStamped] = []
    status: list[ShaperStatus] = []
    ros_node.node.create_subscription(AccelStamped, 'cmd_accel', shaped.append, 10)
    ros_node.node.create_subscription(ShaperStatus, 'shaper_status', status.append, 10)
    pub = ros_node.node.create_publisher(AccelStamped, 'cmd_accel_raw', 10)
    assert ros_node.spin_until(lambda: pub.get_subscription_count() > 0, DISCOVERY_TIMEOUT_S)
    command = AccelStamped()
    command.header.stamp = ros_node.node.get_clock().now().to_msg()  # near the node's clock
    command.accel.linear.x = 1.0  # [m/s^2]
    pub.publish(command)
    assert ros_node.spin_until(lambda: bool(shaped) and bool(status), DISCOVERY_TIMEOUT_S), \
        proc.log()
    assert math.isclose(sum(status[-1].amplitudes), 1.0)


def test_pure_modules_import_without_rclpy() -> None:
    """Every module but the ROS side (*_node.py, ros_*.py) imports with rclpy made unimportable."""
    src = ROOT / 'ros2_ws' / 'src'
    modules = sorted(
        f'{p.parent.name}.{p.stem}'
        for pkg in ('flexlink_common', 'flexlink_sim', 'flexlink_shaper', 'flexlink_tools')
        for p in (src / pkg / pkg).glob('*.py')
        if not p.stem.endswith('_node') and not p.stem.startswith('ros_')
        and p.stem != '__init__')
    assert modules, 'no pure modules found'
    code = ('import importlib, sys\n'
            "sys.modules['rclpy'] = None\n"
            f'for name in {modules!r}:\n'
            '    importlib.import_module(name)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=False)
    assert out.returncode == 0, out.stderr


def test_flexlink_unknown_command_fails_in_one_line() -> None:
    out = subprocess.run([str(ROOT / 'scripts' / 'flexlink'), 'frobnicate'],
                         capture_output=True, text=True, check=False)
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1
    assert 'frobnicate' in lines[0]
    assert 'Traceback' not in out.stderr


def _load_flexlink(monkeypatch, venv: Path):
    """Import scripts/flexlink as a module, with its venv pointed at ``venv``."""
    import importlib.machinery
    import importlib.util

    monkeypatch.setenv('FLEXLINK_VENV', str(venv))
    loader = importlib.machinery.SourceFileLoader('flexlink_cli',
                                                  str(ROOT / 'scripts' / 'flexlink'))
    spec = importlib.util.spec_from_loader('flexlink_cli', loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def test_broken_environment_is_reported_with_the_fix(monkeypatch, tmp_path) -> None:
    """A venv whose python cannot import rclpy: one line that names the fix."""
    (tmp_path / 'bin').mkdir()
    (tmp_path / 'bin' / 'python').symlink_to(sys._base_executable)  # a python without rclpy
    flexlink = _load_flexlink(monkeypatch, tmp_path)
    with pytest.raises(flexlink.SetupError, match='broken') as err:
        flexlink.check_env({'PATH': '/usr/bin:/bin'})
    assert 'scripts/flexlink setup --clean' in str(err.value)
    assert '\n' not in str(err.value)


def test_setup_is_a_no_op_when_nothing_changed(monkeypatch, tmp_path) -> None:
    """The environment in use is current; a changed source file would make it stale."""
    flexlink = _load_flexlink(monkeypatch, Path(sys.prefix))
    assert flexlink.venv_current()
    assert flexlink.build_current()
    monkeypatch.setattr(flexlink, 'WS', tmp_path)  # a workspace whose sources differ
    (tmp_path / 'src').mkdir()
    (tmp_path / 'src' / 'new.py').write_text('changed = True\n')
    assert not flexlink.build_current()


def test_setup_finds_the_modules_a_rename_left_in_the_install_tree(monkeypatch,
                                                                    tmp_path) -> None:
    """colcon never removes an installed module the sources dropped; setup deletes them.

    Only ament_python packages (a setup.py) are compared: a package's generated modules (the
    messages') have no source file of their own.
    """
    flexlink = _load_flexlink(monkeypatch, Path(sys.prefix))
    monkeypatch.setattr(flexlink, 'WS', tmp_path)
    for path in ('src/pkg/setup.py', 'src/pkg/pkg/a.py', 'src/pkg/pkg/sub/b.py',
                 'src/msgs/package.xml'):
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_text('')
    site = tmp_path / 'install/pkg/lib/python3.11/site-packages'
    for path in ('pkg/a.py', 'pkg/old.py', 'pkg/sub/b.py', 'pkg/sub/gone.py',
                 '../../../../msgs/lib/python3.11/site-packages/msgs/_generated.py'):
        (site / path).parent.mkdir(parents=True, exist_ok=True)
        (site / path).write_text('')
    assert flexlink.stale_modules() == [site / 'pkg/old.py', site / 'pkg/sub/gone.py']

def _cache_is_current(source: Path) -> bool:
    """Tell whether the bytecode cache of ``source`` is one Python would read (PEP 552 header)."""
    import importlib.util

    cache = Path(importlib.util.cache_from_source(str(source)))
    if not cache.exists():
        return False
    header, stat = cache.read_bytes()[:16], source.stat()
    return (header[:4] == importlib.util.MAGIC_NUMBER and header[4:8] == bytes(4)
            and int.from_bytes(header[8:12], 'little') == int(stat.st_mtime) & 0xFFFFFFFF
            and int.from_bytes(header[12:16], 'little') == stat.st_size & 0xFFFFFFFF)


def test_the_built_packages_and_scripts_have_a_current_bytecode_cache() -> None:
    """`scripts/flexlink` writes the caches Python skips under PYTHONDONTWRITEBYTECODE.

    After each build for the installed packages, before each run of the suite for the
    scripts and the tests' helpers (not for the test files, which pytest rewrites itself).
    """
    packages = ('flexlink_common', 'flexlink_shaper', 'flexlink_sim', 'flexlink_tools')
    sources = [path for package in packages
               for path in Path(get_package_prefix(package)).glob(f'lib/python*/site-packages/'
                                                                  f'{package}/**/*.py')]
    sources += [*(ROOT / 'scripts').glob('*.py'), ROOT / 'tests' / 'in_process.py']
    assert len(sources) > 100
    stale = [str(path) for path in sources if not _cache_is_current(path)]
    assert not stale
    assert not _cache_is_current(ROOT / 'tests' / 'test_foundation.py')


@pytest.mark.parametrize(('args', 'added'), [
    ([], True),
    (['tests/test_lint.py', '-x', '-q'], True),
    (['-p', 'cpuprof'], True),  # another plugin: still parallel
    (['-n', '0'], False),
    (['-n0'], False),
    (['--numprocesses=3'], False),
    (['--dist', 'loadfile'], False),
    (['-p', 'no:xdist'], False),
])
def test_the_suite_runs_in_workers_unless_the_arguments_say_otherwise(monkeypatch, args,
                                                                       added) -> None:
    import os

    flexlink = _load_flexlink(monkeypatch, Path(sys.prefix))
    extra = flexlink.parallel_args(args)
    assert bool(extra) == added
    if added:  # three workers per CPU this process may use
        assert extra == ['-n', str(3 * len(os.sched_getaffinity(0))), '--dist', 'worksteal']


# A node whose context is shut down from elsewhere while it is still being built: rclpy raises
# from the call under way (here a publish, as a parameter declaration's event does).
BUILT_UNDER_SIGINT = r"""
import rclpy
from flexlink_common.ros_executor import run_node
from std_msgs.msg import Int32

def make():
    node = rclpy.create_node('built_under_sigint')
    pub = node.create_publisher(Int32, 'events', 10)
    rclpy.shutdown()  # what rclpy's own SIGINT handler would do
    pub.publish(Int32())  # RCLError: the publisher's context is invalid
    return node

run_node(make, 'built_under_sigint', args=[])
"""


def test_a_shutdown_while_a_node_is_built_ends_quietly(ros_domain) -> None:
    done = subprocess.run([sys.executable, '-c', BUILT_UNDER_SIGINT], capture_output=True,
                          text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    assert 'Traceback' not in done.stderr


# A node that stops itself, then a finaliser that holds the interpreter's exit open: Python
# has put back the default action of the signals it handled by the time module globals are
# finalised, so a stop signal then (a second Ctrl-C, launch's SIGTERM) would kill the process.
STOPPED_THEN_FINALISED = r"""
import os, signal, sys, time
import rclpy
from flexlink_common.ros_executor import run_node

def make():
    node = rclpy.create_node('stopped_then_finalised')
    node.create_timer(0.01, lambda: os.kill(os.getpid(), signal.SIGTERM))
    return node

class HoldsTheExit:
    def __del__(self, write=os.write, sleep=time.sleep, hold_s=float(sys.argv[1])):
        write(1, b'finalising\n')
        sleep(hold_s)

run_node(make, 'stopped_then_finalised', args=[])
held = HoldsTheExit()
"""
FINALISER_HOLD_S = 2.0  # the window the test signals in [s]


@pytest.mark.parametrize('stop_signal', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_stop_signal_while_the_process_exits_leaves_the_exit_clean(ros_domain,
                                                                      stop_signal) -> None:
    proc = subprocess.Popen([sys.executable, '-c', STOPPED_THEN_FINALISED, str(FINALISER_HOLD_S)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        # Fast DDS logs on stdout too (e.g. a shared-memory port it could not lock, and then
        # takes another): the lines before the finaliser's are the middleware's.
        before: list[str] = []
        while (line := proc.stdout.readline()) not in ('finalising\n', ''):
            before.append(line)
        assert line == 'finalising\n', (before, proc.stderr.read() if proc.stderr else '')
        proc.send_signal(stop_signal)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 0, err
    assert 'Traceback' not in err


# The first warning of a shaper_node built by run_node (which loads the design libraries):
# rclpy's logger looks its caller up (inspect.getframeinfo), and a lookup that has to map the
# modules loaded since the last one calls inspect.getabsfile once per module.
FIRST_WARNING = r"""
import inspect, sys
from flexlink_common import ros_executor
from flexlink_shaper.shaper_node import ShaperNode

calls = []

def run(node):
    real = inspect.getabsfile
    inspect.getabsfile = lambda *a, **k: calls.append(1) or real(*a, **k)
    node.get_logger().warning('the first warning')
    inspect.getabsfile = real

if sys.argv[1] == 'cold':
    ros_executor.warm_caller_lookup = lambda: None
ros_executor.run_node(ShaperNode, 'shaper_node', args=[], run=run)
print(len(calls), sum(hasattr(m, '__file__') for m in list(sys.modules.values())))
"""


def test_a_nodes_first_warning_maps_no_modules(ros_domain) -> None:
    """run_node maps them when the node is built: a first warning in a callback took 45 ms."""
    def lookups(mode: str) -> tuple[int, int]:
        done = subprocess.run([sys.executable, '-c', FIRST_WARNING, mode], capture_output=True,
                              text=True, timeout=60, check=False)
        assert done.returncode == 0, done.stderr
        assert 'the first warning' in done.stderr
        calls, modules = done.stdout.split()
        return int(calls), int(modules)

    warm, modules = lookups('warm')
    cold, _ = lookups('cold')
    assert cold > modules // 2  # the lookup the warm-up spares: one per module
    assert warm < 20, (warm, modules)
