"""The closed-loop pipeline's watch over its processes (flexlink_tools.ros_pipeline)."""

from types import SimpleNamespace

import pytest
from flexlink_tools.ros_pipeline import ClosedLoopRun, PipelineError


class _Exiting:
    """A process that is running at its first status reading and has exited at the next."""

    def __init__(self, name: str, code: int) -> None:
        self.name, self._codes = name, [None, code]
        self.popen = SimpleNamespace(poll=self._poll, returncode=code)

    def _poll(self):
        return self._codes.pop(0) if len(self._codes) > 1 else self._codes[0]

    def poll(self):
        return self.popen.poll()

    def log(self) -> str:
        return 'its last lines'


def _check(*procs) -> None:
    ClosedLoopRun._check(SimpleNamespace(_procs=list(procs), ns='/zv'))


def test_a_generator_that_finishes_between_two_readings_is_not_a_failure():
    """One status reading per process: a generator done at the second was reported exited."""
    _check(_Exiting('flexlink_tools/command_generator', 0))


def test_a_node_that_exits_is_a_failure_named_with_its_status():
    sim = _Exiting('flexlink_sim/sim_node', 1)
    sim.popen.poll()  # it has exited by the watch's reading
    with pytest.raises(PipelineError, match=r'^flexlink_sim/sim_node in /zv exited with 1:'):
        _check(sim)
    generator = _Exiting('flexlink_tools/command_generator', 2)
    generator.popen.poll()
    with pytest.raises(PipelineError, match='exited with 2'):
        _check(generator)
