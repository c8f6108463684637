"""Installed ROS executables as child processes: what ``ros2 run`` and launch do, without them.

An executable is resolved through the ament index exactly as ``ros2 run PKG EXE`` does
(``<prefix>/lib/<pkg>/<exe>``) and started in its own process group: a node started in the
background of a non-interactive shell ignores SIGINT, and the venv's Python re-executes itself
once at start-up (``execve``, same process), so only signalling the whole group reaches the
node. Stopping is SIGINT (a clean shutdown: the recorder closes its bag), then SIGKILL after a
deadline.

A child never outlives the process that started it: :func:`die_with_parent` (the ``preexec_fn``
of every child started here) asks the kernel for SIGINT when the parent dies, however it dies
(SIGKILL, a closed terminal's SIGHUP), through Linux's ``prctl(PR_SET_PDEATHSIG)``; it survives
``execve``. It also restores SIGINT's default disposition, which a background shell's
``SIG_IGN`` would otherwise pass on and make the node deaf to it.
"""

import contextlib
import ctypes
import ctypes.util
import os
import signal
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_prefix
from flexlink_common.process_signals import STACKS_SIGNAL

from flexlink_tools.errors import FlexlinkError

DEFAULT_STOP_TIMEOUT_S = 10.0
STACKS_WAIT_S = 2.0  # for a hung node's stacks to reach its log, before the SIGKILL [s]
#: ``PR_SET_PDEATHSIG`` of Linux's prctl(2) (``<linux/prctl.h>``).
PR_SET_PDEATHSIG = 1
#: What a child gets when its parent dies: SIGINT, the clean shutdown (bags are closed).
PARENT_DEATH_SIGNAL = signal.SIGINT


def die_with_parent(signum: int = PARENT_DEATH_SIGNAL) -> Callable[[], None]:
    """Return a ``preexec_fn`` that makes the child receive ``signum`` when this process dies.

    On systems without ``prctl`` (not Linux) the child only gets SIGINT's default back.
    """
    parent_pid = os.getpid()
    # Loaded here, not in the child: between fork and exec only async-signal-safe work is
    # sound in a multithreaded parent (an rclpy process), and dlopen is not.
    libc = ctypes.CDLL(ctypes.util.find_library('c')) if sys.platform.startswith('linux') \
        else None

    def preexec() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        if libc is None:
            return
        libc.prctl(PR_SET_PDEATHSIG, int(signum), 0, 0, 0)
        if os.getppid() != parent_pid:  # the parent died before prctl: no signal will come
            os.kill(os.getpid(), signum)

    return preexec


class ExecutableError(FlexlinkError, FileNotFoundError):
    """An executable is not installed where ``ros2 run`` looks for it."""


def executable_path(package: str, executable: str) -> Path:
    """Return ``<prefix of package>/lib/<package>/<executable>``.

    Raises
    ------
    ExecutableError
        If the package is not in the ament index or the file is not executable.
    """
    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        msg = f'{package}: no such package in the ament index (is the workspace built?)'
        raise ExecutableError(msg) from None
    path = prefix / 'lib' / package / executable
    if not os.access(path, os.X_OK):
        msg = f'{package} {executable}: {path} is not an executable file'
        raise ExecutableError(msg)
    return path


class RosProcess:
    """One installed executable running in its own process group, its output in a log file.

    Parameters
    ----------
    package, executable : str
        What ``ros2 run`` would be given.
    ros_args : sequence of str
        Arguments after ``--ros-args`` (remaps, ``-p name:=value``, ``--params-file``).
    log_path : Path
        File that receives stdout and stderr.
    env : mapping, optional
        Environment; default this process's.
    prefix : sequence of str, optional
        Command that runs the executable, e.g. ``('ip', 'netns', 'exec', 'host_b')``; it must
        exec it (keep its pid), so that signals to the group reach the node.
    """

    def __init__(self, package: str, executable: str, ros_args: list[str], log_path: Path,
                 env: dict[str, str] | None = None, prefix: Sequence[str] = ()) -> None:
        self.name = f'{package}/{executable}'
        self.argv = [*prefix, str(executable_path(package, executable))]
        if ros_args:
            self.argv += ['--ros-args', *ros_args]
        self.log_path = log_path
        log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = log_path.open('wb')
        try:
            self.popen = subprocess.Popen(self.argv, stdout=self._log, stderr=subprocess.STDOUT,
                                          start_new_session=True,
                                          preexec_fn=die_with_parent(),
                                          env=dict(os.environ if env is None else env))
        except OSError:
            self._log.close()
            raise

    def running(self) -> bool:
        """Return True while the process has not exited."""
        return self.popen.poll() is None

    def poll(self) -> int | None:
        """Return None while the process runs, then its exit status."""
        return self.popen.poll()

    def request_stop(self) -> None:
        """Ask the node to stop: SIGINT to the group, its clean shutdown."""
        self.signal(signal.SIGINT)

    def log(self) -> str:
        """Everything the process has written so far (also after it stopped)."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def signal(self, signum: int) -> None:
        """Send ``signum`` to the whole process group (nothing if it has exited)."""
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.popen.pid, signum)

    def stop(self, timeout_s: float = DEFAULT_STOP_TIMEOUT_S) -> int:
        """SIGINT the group and wait; SIGKILL it if it has not exited in time.

        Before the SIGKILL, ``STACKS_SIGNAL`` and ``STACKS_WAIT_S``: a flexlink node writes
        every thread's stack into the log, which then says where it hung.

        Returns
        -------
        int
            The exit status (negative: killed by that signal).
        """
        if self.running():
            self.request_stop()
            try:
                self.popen.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):  # the node, not its group
                    os.kill(self.popen.pid, STACKS_SIGNAL)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    self.popen.wait(timeout=STACKS_WAIT_S)
                self.signal(signal.SIGKILL)
                self.popen.wait()
        if not self._log.closed:
            self._log.close()
        return self.popen.returncode
