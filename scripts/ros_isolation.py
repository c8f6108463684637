"""The environment that keeps flexlink's ROS processes to themselves on this host.

Three things, used by ``scripts/flexlink`` (for every command, and ``env``), its benchmarks
and the test harness (``conftest.py``):

- :func:`loopback_env`: discovery and data on the loopback interface only. When the range
  asked for is ``LOCALHOST`` (the default here) and the RMW is Fast DDS, the processes get the
  profile ``config/fastdds_localhost.xml`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``: with
  ``LOCALHOST``, Jazzy's rmw_fastrtps adds a UDPv4 transport of its own, without an interface
  whitelist, that binds sockets on 0.0.0.0 and on every interface; ``SUBNET`` leaves the
  participant to the profile, which discovers by unicast to 127.0.0.1 only (the profile's
  comment has the details). Another range (``SUBNET`` for two hosts), another RMW, a
  profile of the user's own, or ``FLEXLINK_LOOPBACK_PROFILE=0`` (see ``SWITCH``) is left
  alone.
- :func:`loopback_domain_env`: the same for a benchmark's processes, in a ``ROS_DOMAIN_ID``
  reserved for them, on the loopback whatever range the caller's environment asks for.
- :func:`run_in_own_domain` (this file's command line): run a command with a ``ROS_DOMAIN_ID``
  of its own, reserved with ``domain_coordinator`` for as long as the command runs (the
  mechanism ament_cmake_ros and the test harness use), so that a demo never sees another run.

Stdlib only (``domain_coordinator`` is imported when a domain is reserved): scripts/flexlink
imports this file before any venv exists.
"""

import contextlib
import os
import signal
import subprocess
import sys
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

PROFILE = Path(__file__).resolve().parent.parent / 'config' / 'fastdds_localhost.xml'
RANGE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
# Fast DDS 2.x (Jazzy's 2.14) reads the first name, 3.x the second.
PROFILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
FAST_DDS_RMWS = ('', 'rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')
# Set to 0 to run with rmw_fastrtps's own LOCALHOST transports (sockets on 0.0.0.0) instead.
SWITCH = 'FLEXLINK_LOOPBACK_PROFILE'
STOP_TIMEOUT_S = 20.0  # a command still running this long after SIGINT is killed [s]


def loopback_env(env: Mapping[str, str]) -> dict[str, str]:
    """Return ``env`` with discovery kept on the loopback interface (see the module docstring).

    Idempotent. An environment that carries this profile and asks for ``LOCALHOST`` again (a
    benchmark reserving a domain inside ``scripts/flexlink``'s environment) gets ``SUBNET``
    back: with ``LOCALHOST`` rmw_fastrtps would add its own transports to the profile's.
    """
    out = dict(env)
    out.setdefault(RANGE, 'LOCALHOST')
    ours = out.get(PROFILE_VARS[0]) == str(PROFILE)
    user_profile = not ours and any(out.get(var) for var in PROFILE_VARS)
    fast_dds = out.get('RMW_IMPLEMENTATION', '') in FAST_DDS_RMWS
    if out.get(SWITCH) != '0' and out[RANGE] == 'LOCALHOST' and fast_dds and not user_profile:
        for var in PROFILE_VARS:
            out[var] = str(PROFILE)
        out[RANGE] = 'SUBNET'
    return out


@contextlib.contextmanager
def loopback_domain_env() -> Iterator[dict[str, str]]:
    """Reserve a ROS domain; yield this process's environment with it, on the loopback.

    ``ROS_DOMAIN_ID`` is the reserved domain (``domain_coordinator``, until the block ends),
    and the range is ``LOCALHOST`` whatever this environment asked for, through
    :func:`loopback_env`: a benchmark's processes never leave the host.
    """
    import domain_coordinator

    with domain_coordinator.domain_id() as domain:
        env = loopback_env({**os.environ, RANGE: 'LOCALHOST'})
        env['ROS_DOMAIN_ID'] = str(domain)
        yield env


def run_in_own_domain(argv: Sequence[str]) -> int:
    """Run ``argv`` with a ROS_DOMAIN_ID reserved for it; return its exit status.

    Ctrl-C reaches the command from the terminal (same process group); a SIGTERM to this
    process is passed on to it as SIGINT.
    """
    import domain_coordinator

    with domain_coordinator.domain_id() as domain:
        env = loopback_env(os.environ)
        env['ROS_DOMAIN_ID'] = str(domain)
        child = subprocess.Popen(list(argv), env=env)

        def forward(_signum: int, _frame: object) -> None:
            with contextlib.suppress(ProcessLookupError):
                child.send_signal(signal.SIGINT)

        # A terminal's Ctrl-C reaches the child itself; a second SIGINT would cut its cleanup.
        signal.signal(signal.SIGINT, lambda _signum, _frame: None)
        signal.signal(signal.SIGTERM, forward)
        try:
            return child.wait()
        finally:
            if child.poll() is None:
                forward(signal.SIGINT, None)
                try:
                    child.wait(timeout=STOP_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    child.kill()
                    child.wait()


if __name__ == '__main__':
    if len(sys.argv) < 2:
        usage = 'usage: ros_isolation.py COMMAND [ARG...]'
        raise SystemExit(usage)
    sys.exit(run_in_own_domain(sys.argv[1:]))
