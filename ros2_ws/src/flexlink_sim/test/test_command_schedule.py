import math

import pytest
from flexlink_sim.command_schedule import BaseCommand, CommandSchedule
from flexlink_sim.errors import InvalidInputError


def test_commands_apply_at_their_stamps_and_hold() -> None:
    sched = CommandSchedule(timeout_s=1.0)
    sched.push(BaseCommand(0.5, 2.0, 20.0), now_s=0.0)
    sched.push(BaseCommand(0.7, -1.0, -10.0), now_s=0.0)
    assert sched.at(0.4).command is None
    assert sched.at(0.5).accel_mps2 == 2.0
    assert sched.at(0.69).force_n == 20.0
    assert sched.at(0.7).accel_mps2 == -1.0
    assert sched.late_count == 0


def test_timeout_falls_back_to_zero() -> None:
    sched = CommandSchedule(timeout_s=0.1)
    sched.push(BaseCommand(1.0, 3.0, 30.0), now_s=0.0)
    assert sched.at(1.05).accel_mps2 == 3.0
    applied = sched.at(1.2)
    assert applied.timed_out
    assert applied.accel_mps2 == 0.0


def test_late_command_applies_now_and_is_counted() -> None:
    sched = CommandSchedule(timeout_s=1.0)
    sched.at(2.0)
    sched.push(BaseCommand(1.5, 1.0, 10.0), now_s=2.0)
    assert sched.late_count == 1
    assert sched.at(2.0).accel_mps2 == 1.0
    # A later command stamped before "now" is late too, not out of order.
    sched.push(BaseCommand(1.8, 2.0, 20.0), now_s=2.0)
    assert sched.late_count == 2


@pytest.mark.parametrize('bad', [
    BaseCommand(math.nan, 1.0, 1.0), BaseCommand(1.0, math.inf, 1.0),
    BaseCommand(1.0, 1.0, -math.inf)])
def test_non_finite_rejected_and_state_kept(bad: BaseCommand) -> None:
    sched = CommandSchedule(timeout_s=1.0)
    sched.push(BaseCommand(0.5, 1.0, 10.0), now_s=0.0)
    with pytest.raises(InvalidInputError, match='finite'):
        sched.push(bad, now_s=0.0)
    assert sched.at(0.6).accel_mps2 == 1.0


def test_newer_command_supersedes_queued_later_stamps() -> None:
    sched = CommandSchedule(timeout_s=1.0)
    sched.push(BaseCommand(0.5, 1.0, 10.0), now_s=0.0)
    sched.push(BaseCommand(0.6, 9.0, 90.0), now_s=0.0)  # e.g. a provisional tail sample
    sched.push(BaseCommand(0.55, 2.0, 20.0), now_s=0.0)  # the real input, stamped earlier
    assert sched.superseded_count == 1
    assert sched.at(0.52).accel_mps2 == 1.0
    assert sched.at(0.7).accel_mps2 == 2.0  # the 9.0 command never applies


@pytest.mark.parametrize('timeout', [0.0, -1.0, math.nan, math.inf])
def test_bad_timeout(timeout: float) -> None:
    with pytest.raises(InvalidInputError, match=r'^timeout_s'):
        CommandSchedule(timeout_s=timeout)
