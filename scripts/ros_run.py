"""Run an installed ROS executable in the foreground of a CLI, as ``ros2 run`` would.

The child gets its own process group (a node started from a non-interactive shell ignores
SIGINT, and the venv's Python re-executes itself once), keeps this terminal for its output,
and Ctrl-C, SIGTERM and SIGHUP (the terminal closed) reach it as SIGINT, so the recorder closes
its bag. If this CLI dies without a chance to forward anything (SIGKILL), the kernel sends the
child SIGINT (:func:`flexlink_tools.processes.die_with_parent`): no node is left orphaned.
"""

import contextlib
import os
import signal
import subprocess
from collections.abc import Sequence

from flexlink_tools.processes import die_with_parent, executable_path

STOP_TIMEOUT_S = 20.0  # after a forwarded SIGINT, the child may take this long to exit [s]


def run_foreground(package: str, executable: str, ros_args: Sequence[str]) -> int:
    """Start ``package executable --ros-args ros_args``, wait, and return its exit status.

    Raises
    ------
    flexlink_tools.processes.ExecutableError
        If the executable is not installed.
    """
    argv = [str(executable_path(package, executable)), '--ros-args', *ros_args]
    child = subprocess.Popen(argv, start_new_session=True,
                             preexec_fn=die_with_parent())

    def forward(_signum: int, _frame: object) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(child.pid, signal.SIGINT)

    previous = {s: signal.signal(s, forward)
                for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        child.wait()
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if child.poll() is None:  # this CLI died first: do not orphan the node
            forward(signal.SIGINT, None)
            try:
                child.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                os.killpg(child.pid, signal.SIGKILL)
                child.wait()
    return child.returncode
