"""Free-vibration windows after each move, and the trust put in their fits (no ROS)."""

import math

import numpy as np
import pytest
from flexlink_tools.move_windows import MoveWindows, WindowConfig
from flexlink_tools.window_fit import identify

RATE_HZ = 200.0  # signal sample rate [Hz]
F_HZ, ZETA = 1.2, 0.02  # the synthetic fork [Hz], [-]
MOVE_S, PERIOD_S = 2.0, 12.0  # each move's duration and start-to-start period [s]
CONFIG = WindowConfig(window_s=8.0, min_window_s=3.0)


def decay(tau_s: np.ndarray, amplitude_m: float = 0.01) -> np.ndarray:
    """Free decay of the synthetic fork [m] at times tau_s after the move's end."""
    omega = 2.0 * math.pi * F_HZ
    return amplitude_m * np.exp(-ZETA * omega * tau_s) * np.cos(
        omega * math.sqrt(1 - ZETA ** 2) * tau_s)


def feed(cutter: MoveWindows, moves: int, signal=None, command=None):
    """Drive `cutter` with `moves` moves; commands 40 ms ahead of the samples, as in lockstep."""
    out = []
    t = np.arange(0.0, moves * PERIOD_S, 1.0 / RATE_HZ)
    for k, t_s in enumerate(t):
        lead = t_s + 0.04
        phase = lead % PERIOD_S
        accel = 1.0 if phase < MOVE_S else 0.0
        out += cutter.add_command(lead, accel if command is None else command(lead, accel))
        since = t_s % PERIOD_S - MOVE_S
        y = float(decay(np.array([since]))[0]) if since >= 0.0 else 0.0
        out += cutter.add_sample(t_s, y if signal is None else signal(k, t_s, y))
    return out


def test_one_window_per_move_from_its_end():
    windows = feed(MoveWindows(CONFIG), 3)
    assert len(windows) == 3
    for k, w in enumerate(windows):
        assert w.rejection == ''
        assert w.start_s == pytest.approx(k * PERIOD_S + MOVE_S, abs=1.5 / RATE_HZ)
        assert w.end_s - w.start_s == pytest.approx(CONFIG.window_s)
        assert w.time_s[0] >= w.start_s and w.time_s[-1] <= w.end_s
    fit, reason = identify(windows[1].time_s, windows[1].values, 1, 0.9, 0.02)
    assert reason == ''
    assert fit.frequencies_hz[0] == pytest.approx(F_HZ, rel=1e-3)
    assert fit.damping_ratios[0] == pytest.approx(ZETA, rel=0.05)


def test_a_move_that_comes_too_soon_cuts_the_window_and_is_named():
    short = WindowConfig(window_s=20.0, min_window_s=11.0)  # longer than the rest between
    windows = feed(MoveWindows(short), 3)
    assert len(windows) == 3  # the last one cut by the move that starts as the record ends
    assert all('next move started' in w.rejection for w in windows)


@pytest.mark.parametrize(('signal', 'command', 'words'), [
    (lambda k, t, y: math.nan if 300 < t % PERIOD_S * RATE_HZ < 310 else y, None,
     'non-finite sample'),
    (lambda k, t, y: min(y, 0.006), None, 'clipped signal'),
    (lambda k, t, y: 1e-7 * y, None, 'no free vibration'),
    (None, lambda t, a: math.nan if 1.0 < t % PERIOD_S < 1.02 else a, 'non-finite command'),
])
def test_bad_windows_are_rejected_with_the_reason(signal, command, words):
    windows = feed(MoveWindows(CONFIG), 2, signal, command)
    assert len(windows) == 2
    assert all(words in w.rejection for w in windows), [w.rejection for w in windows]
    assert all(len(w.rejection) < 300 for w in windows)  # one line, however many faults


def test_a_gap_without_bad_values_is_named():
    cutter = MoveWindows(CONFIG)
    out = []
    for t_s in np.arange(0.0, 2 * PERIOD_S, 1.0 / RATE_HZ):
        out += cutter.add_command(t_s + 0.04, 1.0 if (t_s + 0.04) % PERIOD_S < MOVE_S else 0.0)
        if 5.0 < t_s % PERIOD_S < 5.5:
            continue  # dropped messages
        since = t_s % PERIOD_S - MOVE_S
        out += cutter.add_sample(t_s, float(decay(np.array([max(since, 0.0)]))[0]))
    assert len(out) == 2 and all(w.rejection.startswith('gap of 0.50') for w in out)
    assert cutter.bad_inputs == 0


def test_lost_messages_and_backward_stamps():
    cutter = MoveWindows(CONFIG)
    cutter.add_command(0.0, 1.0)
    cutter.add_command(1.0, 0.0)  # the move ends: a window opens
    cutter.note_lost(3)
    assert cutter.add_sample(0.5, 0.0) == []
    assert cutter.add_sample(0.4, 0.0) == []  # before the previous one: dropped
    assert cutter.add_command(0.9, 0.0) == []
    assert cutter.bad_inputs == 2
    out = []
    for t_s in np.arange(1.0, 9.5, 0.005):
        out += cutter.add_sample(t_s, float(decay(np.array([t_s - 1.0]))[0]))
    assert len(out) == 1 and out[0].rejection.startswith('3 messages lost')


def test_pure_noise_is_not_trusted():
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 8.0, 1.0 / RATE_HZ)
    fit, reason = identify(t, rng.normal(0.0, 1e-3, t.size), 1, 0.9, 0.02)
    assert reason != ''
    assert fit is None or fit.quality < 0.9


def test_noisy_decay_is_trusted():
    rng = np.random.default_rng(8)
    t = np.arange(0.0, 8.0, 1.0 / RATE_HZ)
    fit, reason = identify(t, decay(t) + rng.normal(0.0, 1e-4, t.size), 1, 0.9, 0.02)
    assert reason == '', reason
    assert fit.frequencies_hz[0] == pytest.approx(F_HZ, rel=5e-3)
