"""Isolation of flexlink's ROS processes: loopback-only sockets, a domain of their own.

The environment comes from scripts/ros_isolation.py (used by scripts/flexlink and conftest.py):
with the Fast DDS profile config/fastdds_localhost.xml no socket of a node may be bound beyond
127.0.0.1, and pub/sub between processes must still work, large messages included.
"""

import importlib.machinery
import importlib.util
import ipaddress
import os
import socket
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DISCOVERY_TIMEOUT_S = 20.0
LARGE_MESSAGE_BYTES = 4_000_000  # far above a UDP datagram (64 KiB): fragments or shared memory
UDP_TABLES = {'udp': socket.AF_INET, 'udp6': socket.AF_INET6}
TCP_TABLES = {'tcp': socket.AF_INET, 'tcp6': socket.AF_INET6}
TCP_LISTEN = '0A'  # st column of /proc/net/tcp (include/net/tcp_states.h)


def _load(name: str, path: Path) -> object:
    loader = importlib.machinery.SourceFileLoader(name, str(path))
    module = importlib.util.module_from_spec(importlib.util.spec_from_loader(name, loader))
    loader.exec_module(module)
    return module


ros_isolation = _load('ros_isolation', ROOT / 'scripts' / 'ros_isolation.py')


def proc_address(hex_addr: str, family: int) -> ipaddress._BaseAddress:
    """Decode a local_address of /proc/net/{udp,udp6,tcp,tcp6} (host byte order words)."""
    raw = bytes.fromhex(hex_addr)
    words = b''.join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    return ipaddress.ip_address(socket.inet_ntop(family, words))


def group_pids(pgid: int) -> list[int]:
    """Every process in process group ``pgid`` (a node and the venv's re-exec of it)."""
    pids = []
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / 'stat').read_text()
            except OSError:
                continue
            if int(stat.rpartition(')')[2].split()[2]) == pgid:
                pids.append(int(entry.name))
    return pids


def bound_sockets(pid: int) -> list[tuple[str, ipaddress._BaseAddress, int]]:
    """(table, local address, port) of every UDP socket and listening TCP socket of ``pid``."""
    inodes = set()
    for fd in Path(f'/proc/{pid}/fd').iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith('socket:['):
            inodes.add(target[len('socket:['):-1])
    found = []
    for table, family in {**UDP_TABLES, **TCP_TABLES}.items():
        for line in Path(f'/proc/{pid}/net/{table}').read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] not in inodes or (table in TCP_TABLES and fields[3] != TCP_LISTEN):
                continue
            addr, port = fields[1].split(':')
            found.append((table, proc_address(addr, family), int(port, 16)))
    return found


def loopback() -> dict[str, str]:
    """This environment, asking for LOCALHOST (which brings the loopback profile)."""
    base = {k: v for k, v in os.environ.items() if k not in ros_isolation.PROFILE_VARS}
    base.pop(ros_isolation.SWITCH, None)
    return ros_isolation.loopback_env({**base, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})


def test_localhost_discovery_gets_the_loopback_profile() -> None:
    env = ros_isolation.loopback_env({})  # LOCALHOST is the default range
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    for var in ros_isolation.PROFILE_VARS:
        assert env[var] == str(ROOT / 'config' / 'fastdds_localhost.xml')
    assert ros_isolation.loopback_env(env) == env  # idempotent
    # LOCALHOST asked again inside that environment (a benchmark reserving a domain): still
    # SUBNET, or rmw_fastrtps would add its own transports to the profile's
    assert ros_isolation.loopback_env({**env, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}) == env
    opted_out = {ros_isolation.SWITCH: '0'}
    assert ros_isolation.loopback_env(opted_out) == {**opted_out,
                                                     'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


def test_other_ranges_rmws_and_user_profiles_are_left_alone() -> None:
    two_hosts = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_STATIC_PEERS': '10.0.0.2'}
    assert ros_isolation.loopback_env(two_hosts) == two_hosts
    cyclone = {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}
    assert ros_isolation.loopback_env(cyclone) == {**cyclone,
                                                   'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    own = {'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/my_profile.xml'}
    assert ros_isolation.loopback_env(own) == {**own, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


def test_profile_names_only_the_loopback() -> None:
    import xml.etree.ElementTree as ET

    ns = {'d': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    tree = ET.parse(ros_isolation.PROFILE)
    kinds = [t.text for t in tree.iterfind('.//d:transport_descriptor/d:type', ns)]
    assert sorted(kinds) == ['SHM', 'UDPv4']
    assert [a.text for a in tree.iterfind('.//d:interfaceWhiteList/d:address', ns)] == \
        ['127.0.0.1']
    assert tree.find('.//d:useBuiltinTransports', ns).text == 'false'
    addresses = {a.text for a in tree.iterfind('.//d:locator/d:udpv4/d:address', ns)}
    assert addresses == {'127.0.0.1'}


def test_node_binds_no_socket_beyond_the_loopback(ros_node, tmp_path) -> None:
    from flexlink_tools.processes import RosProcess

    # The harness's own environment, as every test's node gets it: the profile is the default.
    env = dict(os.environ)
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(ros_isolation.PROFILE)
    proc = RosProcess('flexlink_shaper', 'shaper_node', [], tmp_path / 'shaper.log', env=env)
    try:
        assert ros_node.spin_until(lambda: 'shaper_node' in ros_node.node.get_node_names(),
                                   DISCOVERY_TIMEOUT_S), proc.log()
        # The node, and this test process (its ros_node participant found the node above).
        pids = [*group_pids(proc.popen.pid), os.getpid()]
        sockets = [s for pid in pids for s in bound_sockets(pid)]
        udp = [s for s in sockets if s[0] in UDP_TABLES]
        assert udp, f'no UDP socket found for the node: {sockets}'  # the check sees something
        beyond = [s for s in sockets if not s[1].is_loopback]
        assert not beyond, f'sockets beyond 127.0.0.1: {beyond}'
        assert proc.popen.poll() is None, proc.log()
    finally:
        proc.stop()


PUBLISHER = """
import sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt8MultiArray
size, count = int(sys.argv[1]), int(sys.argv[2])
rclpy.init()
node = rclpy.create_node('large_publisher')
pub = node.create_publisher(UInt8MultiArray, 'large', QoSProfile(
    depth=count, reliability=ReliabilityPolicy.RELIABLE))
deadline = time.monotonic() + float(sys.argv[3])
while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
msg = UInt8MultiArray()
msg.data = bytes(range(256)) * (size // 256)
for _ in range(count):
    pub.publish(msg)
while time.monotonic() < deadline:  # until the test has them all and stops this process
    rclpy.spin_once(node, timeout_sec=0.05)
"""


def test_large_messages_cross_processes_on_the_loopback(ros_node, tmp_path) -> None:
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt8MultiArray

    count = 3
    got: list[bytes] = []
    ros_node.node.create_subscription(
        UInt8MultiArray, 'large', lambda m: got.append(bytes(m.data)),
        QoSProfile(depth=count, reliability=ReliabilityPolicy.RELIABLE))
    log = (tmp_path / 'publisher.log').open('w')
    pub = subprocess.Popen([sys.executable, '-c', PUBLISHER, str(LARGE_MESSAGE_BYTES),
                            str(count), str(3 * DISCOVERY_TIMEOUT_S)],
                           stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                           env=loopback())
    try:
        assert ros_node.spin_until(lambda: len(got) >= count, 3 * DISCOVERY_TIMEOUT_S), \
            (len(got), (tmp_path / 'publisher.log').read_text())
    finally:
        pub.kill()
        pub.wait()
        log.close()
    expected = bytes(range(256)) * (LARGE_MESSAGE_BYTES // 256)
    assert all(data == expected for data in got)


def test_demo_runs_in_a_domain_of_its_own(ros_domain) -> None:
    probe = ('import os; print(os.environ["ROS_DOMAIN_ID"], '
             'os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"])')
    out = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'ros_isolation.py'),
                          sys.executable, '-c', probe], capture_output=True, text=True,
                         timeout=60, check=False, env=loopback())
    assert out.returncode == 0, out.stderr
    domain, profile = out.stdout.split()
    assert 1 <= int(domain) <= 100
    assert int(domain) != ros_domain  # this run's domain is reserved, so it cannot be taken
    assert profile == str(ros_isolation.PROFILE)


def test_a_benchmark_domain_is_reserved_and_kept_on_the_loopback(monkeypatch,
                                                                 ros_domain) -> None:
    """loopback_domain_env: a reserved domain, and the loopback even if SUBNET was asked."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    monkeypatch.delenv('FASTRTPS_DEFAULT_PROFILES_FILE', raising=False)
    monkeypatch.delenv('FASTDDS_DEFAULT_PROFILES_FILE', raising=False)
    with ros_isolation.loopback_domain_env() as env:
        assert 1 <= int(env['ROS_DOMAIN_ID']) <= 100
        assert int(env['ROS_DOMAIN_ID']) != ros_domain  # reserved by this run's tests
        assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(ros_isolation.PROFILE)
        assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'  # the profile's way to it
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'  # this process untouched


def test_flexlink_demo_goes_through_the_own_domain_runner(monkeypatch, ros_domain) -> None:
    monkeypatch.setenv('FLEXLINK_VENV', sys.prefix)
    flexlink = _load('flexlink_cli', ROOT / 'scripts' / 'flexlink')
    started: list[list[str]] = []
    monkeypatch.setattr(flexlink, 'exec_in_env', lambda env, argv: started.append(argv))
    flexlink.main(['demo', '--help'])
    assert started[0][1] == str(ROOT / 'scripts' / 'ros_isolation.py')
    assert started[0][2:] == [str(flexlink.venv_python()), str(ROOT / 'scripts' / 'demo.py'),
                              '--help']


def test_env_output_keeps_the_wheels_and_a_sourced_jazzy_is_stock(monkeypatch,
                                                                  tmp_path) -> None:
    """``eval "$(scripts/flexlink env)"`` sets ROS_DISTRO=jazzy yet stays on the wheel venv."""
    venv = tmp_path / 'venv'
    (venv / rclpy_marker()).mkdir(parents=True)  # the wheels' venv has rclpy too
    monkeypatch.setenv('FLEXLINK_VENV', str(venv))
    for var in ('ROS_DISTRO', 'AMENT_PREFIX_PATH'):
        monkeypatch.delenv(var, raising=False)
    flexlink = _load('flexlink_cli', ROOT / 'scripts' / 'flexlink')
    env = flexlink.base_env()
    assert env['ROS_DISTRO'] == 'jazzy'
    workspace = tmp_path / 'install' / 'flexlink_shaper'
    monkeypatch.setattr(os, 'environ', {**env, 'AMENT_PREFIX_PATH':
                                        f'{workspace}{os.pathsep}{env["AMENT_PREFIX_PATH"]}'})
    assert not flexlink.stock_ros()
    stock = tmp_path / 'opt' / 'ros' / 'jazzy'
    (stock / rclpy_marker()).mkdir(parents=True)
    os.environ['AMENT_PREFIX_PATH'] = f'{workspace}{os.pathsep}{stock}'
    assert flexlink.stock_ros()
    os.environ['ROS_DISTRO'] = 'humble'
    assert not flexlink.stock_ros()


def rclpy_marker() -> Path:
    """Where an install prefix registers rclpy in the ament index."""
    return Path('share', 'ament_index', 'resource_index', 'packages', 'rclpy')
