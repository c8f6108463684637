"""Two "hosts" on one machine: Linux network namespaces joined by a veth pair (pure: no ROS).

Each host is a network namespace (``ip netns add``) with its loopback up and one end of a veth
pair, addressed on a private /24 (RFC 1918). Nothing else is routed there, so traffic goes only
to the loopback or to the other namespace. ROS 2 nodes on the two hosts find each other with
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` and ``ROS_STATIC_PEERS`` set to the other host's
address (:meth:`TwoHosts.ros_env`). Taking one end of the veth down cuts the link between the
hosts; up restores it.

A process enters a host through ``ip netns exec NAME`` (:attr:`Host.prefix`, which execs the
command: same pid). Creating namespaces needs CAP_SYS_ADMIN (root); without it
:class:`TwoHosts` raises :class:`NamespaceUnavailableError`.
"""

import contextlib
import itertools
import os
import subprocess
from dataclasses import dataclass

from flexlink_tools.errors import FlexlinkError

SUBNET = '10.231.7'  # private /24 (RFC 1918 10/8) on the veth pair, nowhere else routed
PREFIX_LEN = 24  # [bits]
VETH = 'veth0'  # name of the veth end in each namespace (names are per namespace)
IP_TIMEOUT_S = 10.0  # wall time allowed to one ``ip`` command [s]
_counter = itertools.count()


class NamespaceError(FlexlinkError, OSError):
    """An ``ip`` command for the namespaces failed or did not finish in time."""


class NamespaceUnavailableError(NamespaceError):
    """Network namespaces cannot be created here (not permitted, or no ``ip`` command)."""


@dataclass(frozen=True)
class Host:
    """One network namespace: its name, its address on the veth pair, and its veth end."""

    name: str
    address: str
    veth: str = VETH

    @property
    def prefix(self) -> tuple[str, ...]:
        """Command prefix that runs a program in this namespace."""
        return ('ip', 'netns', 'exec', self.name)


def _ip(*args: str) -> None:
    """Run ``ip ARGS``; raise :class:`NamespaceError` with its message if it fails."""
    try:
        done = subprocess.run(['ip', *args], capture_output=True, text=True,
                              timeout=IP_TIMEOUT_S, check=False)
    except FileNotFoundError:
        msg = 'no ip command (iproute2) to create network namespaces'
        raise NamespaceUnavailableError(msg) from None
    except subprocess.TimeoutExpired:
        msg = f'ip {" ".join(args)}: no answer after {IP_TIMEOUT_S} s'
        raise NamespaceError(msg) from None
    if done.returncode != 0:
        reason = done.stderr.strip().replace('\n', '; ') or f'exit status {done.returncode}'
        msg = f'ip {" ".join(args)}: {reason}'
        raise NamespaceError(msg)


class TwoHosts:
    """Two network namespaces joined by a veth pair, removed again on :meth:`close`.

    Use it as a context manager. Names are unique per process and instance
    (``flx<pid>-<n>a``, ``…b``), so parallel runs never collide; the /24 exists only inside
    the namespaces, so every pair can use the same one.

    Attributes
    ----------
    a, b : Host
        The two hosts, at ``10.231.7.1`` and ``10.231.7.2``.

    Raises
    ------
    NamespaceUnavailableError
        If ``ip netns add`` is not permitted here (the message says why).
    NamespaceError
        If another ``ip`` command fails; what was created is removed again.
    """

    def __init__(self) -> None:
        tag = f'flx{os.getpid()}-{next(_counter)}'
        self.a = Host(f'{tag}a', f'{SUBNET}.1')
        self.b = Host(f'{tag}b', f'{SUBNET}.2')
        self._created: list[Host] = []
        try:
            for host in (self.a, self.b):
                try:
                    _ip('netns', 'add', host.name)
                except NamespaceError as err:
                    if isinstance(err, NamespaceUnavailableError) or any(
                            s in str(err) for s in ('not permitted', 'Permission denied')):
                        msg = f'network namespaces are not permitted here: {err}'
                        raise NamespaceUnavailableError(msg) from None
                    raise
                self._created.append(host)
                _ip('-n', host.name, 'link', 'set', 'lo', 'up')
            # Created inside a, its peer inside b: the pair never appears in this namespace.
            _ip('-n', self.a.name, 'link', 'add', self.a.veth, 'type', 'veth',
                'peer', 'name', self.b.veth, 'netns', self.b.name)
            for host in (self.a, self.b):
                _ip('-n', host.name, 'addr', 'add', f'{host.address}/{PREFIX_LEN}',
                    'dev', host.veth)
                _ip('-n', host.name, 'link', 'set', host.veth, 'up')
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> 'TwoHosts':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def peer(self, host: Host) -> Host:
        """Return the other host."""
        return self.b if host == self.a else self.a

    def ros_env(self, host: Host, domain_id: int) -> dict[str, str]:
        """Environment of a ROS process on ``host``: discovery over the veth to the peer only."""
        return {'ROS_DOMAIN_ID': str(domain_id), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
                'ROS_STATIC_PEERS': self.peer(host).address}

    def set_link(self, up: bool) -> None:
        """Take b's end of the veth down (the hosts are cut off from each other) or up.

        a's end stays up (it loses its carrier): only the link between the hosts changes, not
        the interfaces the processes on a see.
        """
        _ip('-n', self.b.name, 'link', 'set', self.b.veth, 'up' if up else 'down')

    def close(self) -> None:
        """Delete the veth pair and the namespaces (each ``ip`` call bounded in time)."""
        errors = []
        if self._created:
            # A process still running in a namespace keeps it alive: delete the link itself.
            with contextlib.suppress(NamespaceError):
                _ip('-n', self._created[0].name, 'link', 'del', self._created[0].veth)
        while self._created:
            host = self._created.pop()
            try:
                _ip('netns', 'del', host.name)
            except NamespaceError as err:
                errors.append(str(err))
        if errors:
            raise NamespaceError('; '.join(errors))
