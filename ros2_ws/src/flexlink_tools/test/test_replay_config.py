"""The replay's parameters and publication order (pure)."""

import pytest
from flexlink_tools.errors import ToolConfigError
from flexlink_tools.replay_config import ReplayConfig, schedule_s, timeline


def test_schedule_is_the_recorded_spacing_over_the_rate():
    assert schedule_s([10**9, 10**9 + 500_000_000, 3 * 10**9], 2.0).tolist() == [0.0, 0.25, 1.0]


def test_clock_ticks_cover_the_messages_and_come_first_at_equal_offsets():
    events = timeline([0.0, 0.25, 1.0], 4.0)
    ticks = [o for o, k in events if k == -1]
    assert ticks == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert [k for _, k in events if k >= 0] == [0, 1, 2]
    assert events[:2] == [(0.0, -1), (0.0, 0)]  # the clock never lags a message
    assert [o for o, _ in events] == sorted(o for o, _ in events)
    assert timeline([0.0, 0.3], 0.0) == [(0.0, 0), (0.3, 1)]  # no clock
    assert timeline([], 10.0) == []


@pytest.mark.parametrize('rate_hz', [-1.0, 0.5, 1000.5, float('nan')])
def test_a_bad_clock_rate_is_refused_naming_the_parameter(rate_hz):
    with pytest.raises(ToolConfigError, match=r'^clock_rate_hz'):
        ReplayConfig(bag='runs/x', clock_rate_hz=rate_hz)


def test_clock_rate_zero_and_in_range_are_accepted():
    assert ReplayConfig(bag='runs/x').clock_rate_hz == 0.0
    assert ReplayConfig(bag='runs/x', clock_rate_hz=100.0).clock_rate_hz == 100.0


@pytest.mark.parametrize('namespace', ['bad ns', '/1abc', 'a//b', '{x}', '~/x', 'ä'])
def test_a_namespace_that_cannot_hold_topics_is_refused(namespace):
    with pytest.raises(ToolConfigError, match=r'^target_namespace: namespace .* has '):
        ReplayConfig(bag='runs/x', target_namespace=namespace)


@pytest.mark.parametrize('namespace', ['', '/', 'retuned', '/a/b_2/', '//x', '_a'])
def test_a_ros_namespace_is_taken(namespace):
    assert ReplayConfig(bag='runs/x', target_namespace=namespace).target_namespace == namespace
