"""LogClock: log times between /clock steps, extrapolated on the steady clock, monotonic."""

import numpy as np
import pytest
from flexlink_tools.log_clock import LogClock

MS = 1_000_000  # [ns]


def simulate(clock_period_ms: float, rtf: float, msg_period_ms: float, duration_s: float,
             jitter_ms: float = 0.0, seed: int = 0):
    """A stepping clock (real-time factor rtf) and messages stamped on the true sim time.

    Returns the true sim time of each message [ns] and its log time [ns].
    """
    rng = np.random.default_rng(seed)
    log_clock = LogClock()
    truth, logged = [], []
    wall_ns = 0.0
    next_step_ns = 0.0
    clock_ns = 0
    sim_step_ns = round(clock_period_ms * MS * rtf)
    while wall_ns < duration_s * 1e9:
        while next_step_ns <= wall_ns:  # the /clock steps seen so far, late by the jitter
            clock_ns += sim_step_ns
            log_clock.step(clock_ns, int(next_step_ns + rng.uniform(0, jitter_ms) * MS))
            next_step_ns += clock_period_ms * MS
        truth.append(wall_ns * rtf + sim_step_ns)  # the sim time the message was made at
        logged.append(log_clock.stamp(clock_ns, int(wall_ns)))
        wall_ns += msg_period_ms * MS
    return np.array(truth), np.array(logged)


@pytest.mark.parametrize('rtf', [1.0, 5.0, 0.5])
def test_no_staircase_and_within_one_step(rtf) -> None:
    truth, logged = simulate(clock_period_ms=20.0, rtf=rtf, msg_period_ms=2.0, duration_s=2.0,
                             jitter_ms=1.0)
    assert np.all(np.diff(logged) >= 0)  # monotonic
    steady = logged[50:]  # once the rate window is full
    # The staircase logs 10 messages per 20 ms step at one time: here they differ.
    assert np.mean(np.diff(steady) == 0) < 0.05
    # Extrapolated log times follow the true time to a fraction of a step (20 ms * rtf).
    error_ns = steady - truth[50:]
    step_ns = 20.0 * MS * rtf
    assert np.ptp(error_ns) < 0.35 * step_ns, np.ptp(error_ns) / step_ns


def test_the_plain_clock_reading_is_a_staircase() -> None:
    """What the node's clock alone gives (the rule's baseline): equal runs of 10."""
    log_clock = LogClock(window_steps=1)
    stamps = [log_clock.stamp(clock_ns=(k // 10) * 20 * MS, steady_ns=(k // 10) * 20 * MS)
              for k in range(100)]
    assert len(set(stamps)) == 10


def test_a_paused_clock_is_not_run_past_one_step() -> None:
    log_clock = LogClock()
    for k in range(20):
        log_clock.step(k * 10 * MS, k * 10 * MS)
    newest = 19 * 10 * MS
    # The clock stops (a lockstep simulation waits): the log time stops a step ahead.
    assert log_clock.stamp(newest, newest + 5 * MS) == newest + 5 * MS
    assert log_clock.stamp(newest, newest + 500 * MS) == newest + 10 * MS
    # It resumes below what was logged: held until the clock catches up, never back.
    log_clock.step(newest + 2 * MS, newest + 600 * MS)
    assert log_clock.stamp(newest + 2 * MS, newest + 600 * MS) == newest + 10 * MS


def test_a_backward_jump_restarts() -> None:
    log_clock = LogClock()
    for k in range(20):
        log_clock.step(10**9 + k * 10 * MS, k * 10 * MS)
    assert log_clock.stamp(10**9 + 190 * MS, 195 * MS) > 10**9
    assert log_clock.stamp(5 * MS, 200 * MS) == 5 * MS  # the clock went back: so does the log


def test_window_must_be_positive() -> None:
    with pytest.raises(ValueError, match=r'^window_steps'):
        LogClock(window_steps=0)
